"""The NDT oracle: value iteration is optimal on its MDP (brute force), the MDP's shortcuts
equal the exhaustive computation, the replica is the env, and the policy plans well."""

import math
from pathlib import Path

import numpy as np
import pytest

from camp_mujoco.envs.reward import RewardParams, RewardWeights
from camp_mujoco.planners.oracle import mdp as oracle_module
from camp_mujoco.planners.decision_model import DecisionModel
from camp_mujoco.planners.oracle import OraclePolicy, oracle_mdp, solve_oracle
from camp_mujoco.radio.handover import a3_along_paths
from camp_mujoco.radio import BaseStation, RadioConfig, RadioMap
from camp_mujoco.radio.handover import A3HandoverTracker
from camp_mujoco.world import Box, Goal, Layout, Rect


@pytest.fixture(scope="module")
def model():
    return DecisionModel.from_backend()


_RACK = Box(2.6, 0.0, 3.4, 2.0, height=2.0, name="rack")
_STATIONS = (BaseStation("west", 0.5, 4.5, 3.0), BaseStation("east", 5.5, 0.5, 3.0),
             BaseStation("north", 3.0, 4.8, 3.0))


def _small_world(obstacles=(), n_stations=2, **radio):
    layout = Layout(width=6.0, depth=5.0, resolution=0.25, obstacles=tuple(obstacles),
                    start_region=Rect(0.5, 0.5, 1.5, 1.5), goal=Goal(5.0, 1.2, 0.5),
                    robot_radius=0.4)
    options = dict(model="InF-SL", shadowing=False, hysteresis_db=1.0, time_to_trigger_s=0.0)
    config = RadioConfig(**{**options, **radio})
    return layout, RadioMap.build(layout, _STATIONS[:n_stations], config, seed=0), config


def _brute_force(reward, nxt, terminal, start: int, depth: int) -> float:
    """Best undiscounted return over every action sequence of length <= depth."""
    states = np.array([start])
    returns = np.array([0.0])
    best = -np.inf
    for _ in range(depth):
        r = returns[:, None] + reward[states]  # (B, 8)
        done = terminal[states]
        if done.any():
            best = max(best, r[done].max())
        states = nxt[states][~done]
        returns = r[~done]
        if not len(states):
            break
    return best


# ------------------------------------------------------------------ the MDP and VI
@pytest.mark.parametrize("robust", [False, True])
def test_value_iteration_equals_brute_force(model, robust):
    layout, radio_map, config = _small_world([_RACK])
    reward, nxt, terminal = oracle_mdp(layout, radio_map, config, model, robust=robust)
    sol = solve_oracle(layout, radio_map, config, model, robust=robust)
    ny, nx = layout.shape
    for x, y, heading in ((1.5, 3.0, 0), (2.2, 2.9, 7), (4.0, 3.5, 7)):
        iy, ix = layout.to_cell([x, y])
        serving = int(radio_map.serving_cell[iy, ix])
        state = ((iy * nx + ix) * 8 + heading) * radio_map.n_cells + serving
        brute = _brute_force(reward, nxt, terminal, state, depth=7)
        assert sol.value[iy, ix, heading, serving] == pytest.approx(brute, abs=1e-9)
        assert brute > 90  # the goal is reachable around the rack within 7 decisions
    # and the values are a fixed point of the Bellman optimality operator everywhere
    value = sol.value.reshape(-1)
    backup = (reward + np.where(terminal, 0.0, value[nxt])).max(1)
    np.testing.assert_allclose(backup, value, atol=1e-5)


def test_open_floor_motion_only_value_by_hand(model):
    layout, radio_map, config = _small_world()
    motion = RewardWeights(1.0, 0.0, 0.0)
    reward, nxt, terminal = oracle_mdp(layout, radio_map, config, model, weights=motion)
    sol = solve_oracle(layout, radio_map, config, model, weights=motion)
    ny, nx = layout.shape
    eps = RewardParams().time_penalty
    goal = (5.0, 1.2)
    iy, ix = layout.to_cell([1.125, 1.125])
    d0 = math.dist(layout.cell_centers()[iy, ix], goal)
    # Follow the greedy policy: the return telescopes to 100 + d(c0) - d(c_n) - n * eps.
    state = ((iy * nx + ix) * 8 + 0) * 2 + 0
    total, n = 0.0, 0
    while True:
        action = int(np.argmax(reward[state] + np.where(terminal[state], 0.0,
                                                          sol.value.reshape(-1)[nxt[state]])))
        total += reward[state, action]
        if terminal[state, action]:
            break
        cell = nxt[state, action] // 16
        d_last = math.dist(layout.cell_centers().reshape(-1, 2)[cell], goal)
        state = nxt[state, action]
        n += 1
    assert total == pytest.approx(sol.value[iy, ix, 0, 0])
    assert total == pytest.approx(100.0 + d0 - d_last - n * eps)
    # at least 3 full steps before the (planning) goal circle can be reached: 3.9 m away,
    # 0.5 m tolerance + half a cell diagonal
    assert n >= 3 and total <= 100.0 + d0 - 3 * eps


def test_terminal_rewards_are_exactly_goal_or_collision(model):
    layout, radio_map, config = _small_world([_RACK])
    reward, _, terminal = oracle_mdp(layout, radio_map, config, model,
                                     weights=RewardWeights(1.0, 0.0, 0.0))
    values = np.unique(reward[terminal])
    np.testing.assert_array_equal(values, [-100.0, 100.0])


def test_goal_margin_widens_the_planning_goal(model):
    layout, radio_map, config = _small_world()
    _, _, exact = oracle_mdp(layout, radio_map, config, model, goal_margin=0.0)
    _, _, wide = oracle_mdp(layout, radio_map, config, model)  # half a cell diagonal
    assert (wide >= exact).all() and wide.sum() > exact.sum()


# ------------------------------------------------------------------------ A3 rule
@pytest.mark.parametrize("n_cells, ttt, steady", [(2, 0.256, True), (3, 0.256, True),
                                                   (3, 0.0, True), (2, 0.08, True),
                                                   (3, 0.1, False)])
def test_a3_along_paths_equals_the_tracker(n_cells, ttt, steady):
    rng = np.random.default_rng(n_cells * 100 + int(ttt * 1000))
    n, s = 300, 60
    rsrp = np.cumsum(rng.normal(0.0, 1.5, (n, s, n_cells)), axis=1) - 80.0
    dt = np.full(s, 0.04) if steady else rng.uniform(0.01, 0.07, s)
    ends = rng.integers(0, s, n)
    live = np.arange(s)[None, :] <= ends[:, None]
    total = 0
    for serving in range(n_cells):
        handovers, after = a3_along_paths(rsrp.transpose(2, 0, 1), serving, live, dt, 3.0,
                                            0.5, ttt)
        for i in range(n):
            tracker = A3HandoverTracker(3.0, 0.5, ttt, n_cells)
            tracker.reset(rsrp[i, 0], serving=serving)
            m = ends[i] + 1
            count, trace = tracker.update_path(rsrp[i, :m], dt[:m])
            assert handovers[i] == count
            np.testing.assert_array_equal(after[i, :m], trace)
        total += handovers.sum()
    assert total > 50  # the random walks do cross the A3 threshold, often more than once


@pytest.mark.parametrize("n_stations, ttt, robust", [(2, 0.256, False), (2, 0.256, True),
                                                      (3, 0.0, True), (3, 0.256, False)])
def test_mdp_shortcuts_equal_the_exhaustive_computation(model, n_stations, ttt, robust):
    """Quiet / single-handover classes by bounds and the footprint sums give exactly what
    running every path through the A3 rule gives."""
    layout, radio_map, config = _small_world([_RACK], n_stations=n_stations, shadowing=True,
                                             time_to_trigger_s=ttt)
    args = (layout, radio_map, config, model, RewardWeights(), RewardParams(), 1,
            layout.resolution / math.sqrt(2.0), robust, layout.resolution / math.sqrt(2.0))
    fast = oracle_module._transitions(*args)
    slow = oracle_module._transitions(*args, exhaustive=True)
    np.testing.assert_allclose(fast[0], slow[0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(fast[1], slow[1])
    np.testing.assert_array_equal(fast[2], slow[2])
    assert ((fast[0] < -5) & ~fast[2]).any()  # some transitions hand over (-10 each)


def test_robust_handovers_are_never_fewer(model):
    layout, radio_map, config = _small_world([_RACK], n_stations=3, shadowing=True,
                                             time_to_trigger_s=0.256)
    centre = oracle_mdp(layout, radio_map, config, model)[0]
    robust = oracle_mdp(layout, radio_map, config, model, robust=True)[0]
    # same motion and signal terms; the robust handover count is the worst over the cell
    assert (robust <= centre + 1e-9).all() and (robust < centre - 5).any()


# --------------------------------------------------------------- replica and policy
def _scenario(layout, radio_map_config, stations=_STATIONS[:2]):
    from camp_mujoco.scenario import Scenario

    return Scenario(name="tiny", description="hand-made", path=Path("/nonexistent/tiny.toml"),
                    seed=0, layout=layout, base_stations=stations, radio_config=radio_map_config,
                    hash="tiny")


def _tiny_env():
    from camp_mujoco.envs.camp_nav import CampNavEnv

    layout = Layout(width=6.0, depth=5.0, resolution=0.25, obstacles=(),
                    start_region=Rect(0.5, 0.5, 1.5, 1.5), goal=Goal(4.0, 2.5, 0.5),
                    robot_radius=0.4)
    config = RadioConfig(model="InF-SL", shadowing=True, hysteresis_db=1.0,
                         time_to_trigger_s=0.256)
    return CampNavEnv(_scenario(layout, config))


def _same_state(a, b):
    assert a.serving == b.serving
    np.testing.assert_allclose([a.x, a.y], [b.x, b.y], rtol=0, atol=1e-12)
    assert abs(math.remainder(a.yaw - b.yaw, 2 * math.pi)) < 1e-12
    np.testing.assert_allclose(a.timers, b.timers, rtol=0, atol=1e-9)


@pytest.mark.parametrize("scenario", ["thesis", "three_cell"])
def test_replica_step_equals_env_step(scenario):
    import gymnasium as gym

    import camp_mujoco  # noqa: F401
    from camp_mujoco.experiments.evaluation import evaluation_starts
    from camp_mujoco.planners.astar import AStarPolicy
    from camp_mujoco.planners.replica import EnvReplica

    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario)
    replica = EnvReplica(env)
    astar = AStarPolicy(env)
    rng = np.random.default_rng(1)
    seen = {"handover": 0, "goal": 0, "collision": 0}
    for i, start in enumerate(evaluation_starts(env, 4, 7)):
        obs, _ = env.reset(options={"start": start})
        for _ in range(80):
            state = replica.state_of_env()
            # A* with random detours: reaches the goal, crosses cells, sometimes collides
            action = astar(obs) if rng.random() < 0.7 or i == 0 else int(rng.integers(8))
            predicted, nxt, done = replica.step(state, action)
            obs, reward, terminated, truncated, info = env.step(action)
            assert reward == pytest.approx(predicted, abs=1e-9)
            assert done == terminated
            seen["handover"] += info["handovers"]
            if terminated:
                seen["goal" if info["is_success"] else "collision"] += 1
                break
            _same_state(nxt, replica.state_of_env())
    env.close()
    assert seen["handover"] > 0 and seen["goal"] > 0


def test_value_from_pose_rebases_the_progress(model):
    layout, radio_map, config = _small_world()
    sol = solve_oracle(layout, radio_map, config, model)
    goal = (layout.goal.x, layout.goal.y)
    x, y = 1.05, 2.2  # off the centre (1.125, 2.125) of its cell
    base = sol.value_at(x, y, 0.0, 0)
    rebased = sol.value_from_pose(x, y, 0.0, 0, goal, 1.0)
    assert rebased - base == pytest.approx(math.dist((x, y), goal)
                                           - math.dist((1.125, 2.125), goal))


def _exhaustive(replica, state, depth):
    """Best return over every action sequence of at most ``depth`` decisions that ends the
    episode, in the exact replica."""
    best = -np.inf
    for action in range(8):
        reward, nxt, done = replica.step(state, action)
        if done:
            best = max(best, reward)
        elif depth > 1:
            best = max(best, reward + _exhaustive(replica, nxt, depth - 1))
    return best


def test_oracle_on_a_tiny_map_against_exhaustive_search_in_the_env(model):
    """On an open 6 x 5 m floor with a handover boundary the goal is 4 decisions away: the
    fortified oracle is at least as good as A*, and as good as the best of all 8**4
    sequences in the real env (it sometimes beats them with a fifth decision)."""
    from camp_mujoco.planners.astar import AStarPolicy

    env = _tiny_env()
    scen = env.scenario
    sol = solve_oracle(scen.layout, scen.radio_map, scen.radio_config, model)
    oracle, astar = OraclePolicy(env, sol), AStarPolicy(env)
    for start in ((1.0, 1.0, 0.3), (1.4, 0.7, -2.0), (0.9, 1.4, 1.6), (1.2, 1.2, 3.0)):
        returns = {}
        for name, policy in (("oracle", oracle), ("astar", astar)):
            obs, _ = env.reset(options={"start": start})
            total, terminated, n = 0.0, False, 0
            while not terminated and n < 50:
                obs, reward, terminated, _, _ = env.step(policy(obs))
                total += reward
                n += 1
            returns[name] = total
        env.reset(options={"start": start})
        best = _exhaustive(oracle.replica, oracle.replica.state_of_env(), 4)
        assert returns["oracle"] >= returns["astar"] - 1e-9
        assert best - 0.02 <= returns["oracle"]  # measured: within 0.001 of it, or above
        assert returns["oracle"] > 100
    env.close()


def test_lookahead_equals_exhaustive_search_with_the_value_tail(model):
    env = _tiny_env()
    scen = env.scenario
    sol = solve_oracle(scen.layout, scen.radio_map, scen.radio_config, model)
    policy = OraclePolicy(env, sol, fortify=False, depth=2)
    env.reset(options={"start": (1.2, 1.2, 3.0)})
    state = policy.replica.state_of_env()
    goal = (scen.layout.goal.x, scen.layout.goal.y)
    for action in range(8):
        reward, mid, done = policy.replica.step(state, action)
        if done:
            expected = reward
        else:
            tails = []
            for second in range(8):
                r2, end, done2 = policy.replica.step(mid, second)
                tails.append(r2 if done2 else r2 + sol.value_from_pose(
                    end.x, end.y, end.yaw, end.serving, goal, env.step_length))
            expected = reward + max(tails)
        assert policy.q_values(state)[action] == pytest.approx(expected, abs=1e-12)
    env.close()


@pytest.mark.slow  # 2 x (oracle solve ~20-40 s + 2 evaluations), more under load
@pytest.mark.parametrize("scenario", ["thesis", "long_hall"])
def test_oracle_at_least_as_good_as_astar_on_the_evaluation_starts(scenario):
    """The regression: the oracle scored below the network-blind A* on 'thesis' (110.3 vs
    111.3) and 'long_hall' (135.5 vs 135.6) on the fixed starts with the full reward."""
    import gymnasium as gym

    import camp_mujoco  # noqa: F401
    from camp_mujoco.experiments.evaluation import evaluate, evaluation_starts, summarize
    from camp_mujoco.experiments.sweep import PLANNER_EVAL, planner_policy

    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario)
    starts = evaluation_starts(env, PLANNER_EVAL["eval_starts"], PLANNER_EVAL["eval_seed"])
    astar = evaluate(planner_policy("astar", env), env, starts)
    oracle_policy = planner_policy("oracle", env)
    oracle = evaluate(oracle_policy, env, starts)
    env.close()
    for a, o in zip(astar, oracle):  # per start, by construction of the fortification
        assert o.full_return >= a.full_return - 1e-9
    assert summarize(oracle)["mean_full_return"] >= summarize(astar)["mean_full_return"]
    assert summarize(oracle)["success_rate"] == 1.0
    if scenario == "thesis":  # its own plan wins on most starts, by avoiding the handover
        assert sum(chosen == "oracle" for *_, chosen in oracle_policy.plans) >= 7
        assert summarize(oracle)["mean_full_return"] >= summarize(astar)["mean_full_return"] + 5
