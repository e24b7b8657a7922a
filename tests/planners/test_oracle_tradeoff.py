"""The oracle's trade-off properties on small hand-made maps (issue 14).

**Signal and handover monotonicity hold exactly on the oracle's MDP.** For two weight
vectors that differ only in beta (b1 < b2), with optimal routes r1, r2 from the same state
and D, S, H the route sums of the unweighted terms (the MDP's transitions and terminal flags
do not depend on the weights):

    D(r1) + b1 S(r1) + g H(r1) >= D(r2) + b1 S(r2) + g H(r2)    (r1 optimal for b1)
    D(r2) + b2 S(r2) + g H(r2) >= D(r1) + b2 S(r1) + g H(r1)    (r2 optimal for b2)

and adding them gives (b2 - b1) (S(r2) - S(r1)) >= 0: raising the signal weight never lowers
the signal term of the optimal route, whatever the ties (two routes tied under b1 satisfy
both inequalities too), discretisation or A3 rule, because those shape the MDP, not the
argument. The same holds for gamma and the handover count. Value iteration stops at a
change below 1e-6, so the greedy routes are optimal to about the route length times that;
the tests allow 1e-6 per decision. What the properties do *not* say: the route may stop
reaching the goal. With beta large enough the optimum is to collide at once (the collision
costs 100; a route to the goal costs beta times its summed signal term), and the signal term
is then "better" because the route is short (`test_large_signal_weight_prefers_a_crash`;
measured on 'thesis' at beta = 100, gamma = 10: every start collides).

**Travel time at beta = gamma = 0 does not equal A*'s in general.** With the signal and
handover terms off, the return of a successful episode is

    100 + (d_0 - d_last) / L - epsilon (n - 1)

(the progress telescopes, but the goal decision pays a flat +100, not its progress), where
d_last is the distance to the goal at the start of the goal decision. So the oracle buys a
goal decision that starts closer with extra decisions: epsilon = 0.05 per decision against
up to 1 per metre of d_last. Measured on 'long_hall' (fixed starts, beta = gamma = 0): the
oracle takes 2-5 decisions more than A* on 8 of 10 starts, starting its goal decision at
1.0 m instead of 1.2-1.9 m (+8.4 s mean travel time). Not a defect of the oracle (it
maximises the env's reward; the fortification guarantees it never scores below A*); a
property of eq. 4.1. What holds, and is tested:

- always (from R_oracle >= R_A*, per start): ``epsilon (n_O - n_A) <= (d_last,A -
  d_last,O) / L`` (the extra decisions are paid for by a closer goal decision);
- when the time cost dominates that gain (``epsilon >= 1``: one decision costs more than
  the whole last-decision progress, at most its ~1 m path), the oracle's decision count is
  within one of A*'s on the hand-made maps (both directions).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from camp_mujoco.envs.reward import RewardParams, RewardWeights
from camp_mujoco.planners.decision_model import DecisionModel
from camp_mujoco.planners.oracle import oracle_mdp, solve_oracle
from camp_mujoco.radio import BaseStation, RadioConfig, RadioMap
from camp_mujoco.world import Box, Goal, Layout, Rect

_SETTINGS = dict(deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.too_slow,
                                        HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def model():
    return DecisionModel.from_backend()


@st.composite
def worlds(draw):
    """An 8 x 6 m hall (0.5 m cells) with an optional rack between start and goal, two
    cells at drawn positions, shadowing of a drawn seed with a short decorrelation (so the
    handover boundary bends), and a drawn A3 hysteresis and time-to-trigger."""
    obstacles = ()
    if draw(st.booleans()):
        x0 = draw(st.sampled_from([3.0, 3.5, 4.0]))
        top = draw(st.sampled_from([2.5, 3.0, 3.5]))
        obstacles = (Box(x0, 0.0, x0 + 1.0, top, height=2.0, name="rack"),)
    layout = Layout(width=8.0, depth=6.0, resolution=0.5, obstacles=obstacles,
                    start_region=Rect(0.5, 0.5, 2.0, 2.0), goal=Goal(6.75, 1.25, 0.5),
                    robot_radius=0.4)
    stations = (BaseStation("a", draw(st.floats(0.3, 3.0)), draw(st.floats(3.0, 5.7)), 3.0),
                BaseStation("b", draw(st.floats(5.0, 7.7)), draw(st.floats(0.3, 5.7)), 3.0))
    config = RadioConfig(model="InF-SL", shadowing=True, decorrelation_m=2.0,
                         penetration_loss_db=draw(st.sampled_from([0.0, 6.0])),
                         hysteresis_db=draw(st.sampled_from([0.0, 1.0, 2.0])),
                         time_to_trigger_s=draw(st.sampled_from([0.0, 0.256])))
    radio_map = RadioMap.build(layout, stations, config, seed=draw(st.integers(0, 10_000)))
    # a start cell whose centre is clear of the inflated walls (0.4 m radius + 0.35 m)
    start = (draw(st.floats(1.0, 1.99)), draw(st.floats(1.0, 1.99)), draw(st.integers(0, 7)))
    return layout, radio_map, config, stations, start


def _start_state(layout, radio_map, start) -> int:
    iy, ix = layout.to_cell([start[0], start[1]])
    serving = int(radio_map.serving_cell[iy, ix])
    return ((int(iy) * layout.shape[1] + int(ix)) * 8 + start[2]) * radio_map.n_cells + serving


class _Terms:
    """The MDP's unweighted term rewards (n_states, 8) of one world, built once: delay,
    signal, handover (the MDP is linear in the weights; transitions do not depend on them)."""

    def __init__(self, layout, radio_map, config, model):
        self.world = (layout, radio_map, config, model)
        self.delay, self.nxt, self.terminal = oracle_mdp(*self.world, RewardWeights(1, 0, 0))
        self.signal = oracle_mdp(*self.world, RewardWeights(0, 1, 0))[0]
        self.handover = oracle_mdp(*self.world, RewardWeights(0, 0, 1))[0]

    def route(self, weights: RewardWeights, state: int) -> dict:
        """The oracle's optimal route from ``state``: `solve_oracle`'s policy followed on
        the MDP to a terminal transition; its summed terms, decisions and end."""
        sol = solve_oracle(*self.world, weights=weights)
        policy = sol.policy.reshape(-1)
        out = {"delay": 0.0, "signal": 0.0, "handover": 0.0, "decisions": 0,
               "value": float(sol.value.reshape(-1)[state])}
        for _ in range(10_000):
            a = int(policy[state])
            out["delay"] += self.delay[state, a]
            out["signal"] += self.signal[state, a]
            out["handover"] += self.handover[state, a]
            out["decisions"] += 1
            if self.terminal[state, a]:
                out["end"] = "goal" if self.delay[state, a] > 0 else "collision"
                break
            state = int(self.nxt[state, a])
        else:
            raise AssertionError("the optimal route does not terminate")
        out["handovers"] = round(-out["handover"] / RewardParams().handover_penalty)
        out["return"] = (weights.delay * out["delay"] + weights.signal * out["signal"]
                         + weights.handover * out["handover"])
        return out


def _tolerance(*routes) -> float:
    return 1e-6 * (1 + sum(r["decisions"] for r in routes))


# ------------------------------------------------------------------ exact on the MDP
@settings(max_examples=8, **_SETTINGS)
@given(world=worlds(), betas=st.lists(st.sampled_from([0.0, 0.5, 1.0, 3.0, 10.0, 30.0, 100.0]),
                                      min_size=3, max_size=3, unique=True),
       gamma=st.sampled_from([0.0, 1.0, 10.0]))
def test_raising_the_signal_weight_never_lowers_the_signal_term(model, world, betas, gamma):
    layout, radio_map, config, _, start = world
    terms = _Terms(layout, radio_map, config, model)
    state = _start_state(layout, radio_map, start)
    routes = [terms.route(RewardWeights(1.0, b, gamma), state) for b in sorted(betas)]
    for r in routes:  # the route followed is the optimal one: its return is the value
        assert r["return"] == pytest.approx(r["value"], abs=_tolerance(r))
    for low, high in zip(routes, routes[1:]):
        assert high["signal"] >= low["signal"] - _tolerance(low, high)


@settings(max_examples=8, **_SETTINGS)
@given(world=worlds(), gammas=st.lists(st.sampled_from([0.0, 0.5, 1.0, 3.0, 10.0, 30.0]),
                                       min_size=3, max_size=3, unique=True),
       beta=st.sampled_from([0.0, 1.0, 10.0]))
def test_raising_the_handover_weight_never_raises_the_handover_count(model, world, gammas,
                                                                     beta):
    layout, radio_map, config, _, start = world
    terms = _Terms(layout, radio_map, config, model)
    state = _start_state(layout, radio_map, start)
    routes = [terms.route(RewardWeights(1.0, beta, g), state) for g in sorted(gammas)]
    for r in routes:
        assert r["return"] == pytest.approx(r["value"], abs=_tolerance(r))
    counts = [r["handovers"] for r in routes]
    assert counts == sorted(counts, reverse=True)


def test_the_weights_do_change_the_route_on_a_handover_map(model):
    """Not vacuous: on this map the handover-blind optimum hands over, a high gamma buys a
    route without (longer, so with a lower delay term) and a high beta a better signal."""
    layout = Layout(width=8.0, depth=6.0, resolution=0.5, obstacles=(),
                    start_region=Rect(0.5, 0.5, 2.0, 2.0), goal=Goal(6.75, 1.25, 0.5),
                    robot_radius=0.4)
    stations = (BaseStation("a", 0.5, 0.5, 3.0), BaseStation("b", 7.5, 0.5, 3.0))
    config = RadioConfig(model="InF-SL", shadowing=False, hysteresis_db=1.0,
                         time_to_trigger_s=0.0)
    radio_map = RadioMap.build(layout, stations, config, seed=0)
    terms = _Terms(layout, radio_map, config, model)
    state = _start_state(layout, radio_map, (1.0, 1.0, 0))
    blind = terms.route(RewardWeights(1.0, 0.0, 0.0), state)
    averse = terms.route(RewardWeights(1.0, 0.0, 1000.0), state)
    assert blind["handovers"] >= 1 and blind["end"] == "goal"
    assert averse["handovers"] < blind["handovers"]
    assert averse["delay"] < blind["delay"]
    keen = terms.route(RewardWeights(1.0, 30.0, 0.0), state)  # and beta buys signal
    assert keen["end"] == "goal" and keen["signal"] > blind["signal"] + 0.01


def test_large_signal_weight_prefers_a_crash(model):
    """The degenerate end of the sweep: once beta times the route's signal penalty exceeds
    what the goal is worth, the optimum collides at once; its signal term is then the
    highest (a short route), as the monotonicity says, but it is no trade-off."""
    layout = Layout(width=8.0, depth=6.0, resolution=0.5, obstacles=(),
                    start_region=Rect(0.5, 0.5, 2.0, 2.0), goal=Goal(6.75, 1.25, 0.5),
                    robot_radius=0.4)
    stations = (BaseStation("far", 7.5, 5.5, 3.0),)
    config = RadioConfig(model="InF-DL", shadowing=False, penetration_loss_db=0.0)
    radio_map = RadioMap.build(layout, stations, config, seed=0)
    terms = _Terms(layout, radio_map, config, model)
    state = _start_state(layout, radio_map, (1.25, 1.25, 4))  # facing the west wall
    # good coverage (-74..-62 dBm): the signal penalty is 0.02-0.04 per decision, so only
    # a huge beta makes the 1-decision crash (-100) beat the 5-9 decisions to the goal
    routes = [terms.route(RewardWeights(1.0, b, 0.0), state) for b in (0.0, 100.0, 1e4)]
    assert routes[0]["end"] == "goal" and routes[-1]["end"] == "collision"
    signals = [r["signal"] for r in routes]
    assert signals == sorted(signals)


# ------------------------------------------------------- travel time against A*, in the env
def _scenario(layout, stations, config):
    from camp_mujoco.scenario import Scenario

    return Scenario(name="tiny", description="hand-made", path=Path("/nonexistent/tiny.toml"),
                    seed=0, layout=layout, base_stations=stations, radio_config=config,
                    hash="tiny")


def _episode(env, policy, start):
    """(decisions, time [s], distance to the goal at the start of the last decision [m],
    success) of one rollout."""
    goal = env.layout.goal
    obs, info = env.reset(options={"start": start})
    before, n, done = info["pose"], 0, False
    while not done and n < 200:
        obs, _, done, _, info = env.step(policy(obs))
        n += 1
        if not done:
            before = info["pose"]
    return n, info["time_s"], math.hypot(before[0] - goal.x, before[1] - goal.y), \
        bool(info["is_success"])


@pytest.mark.parametrize("epsilon", [0.05, 1.0])  # the env's time cost, and a dominant one
@settings(max_examples=4, **_SETTINGS)
@given(world=worlds())
def test_motion_only_travel_time_against_astar(model, world, epsilon):
    from camp_mujoco.envs.camp_nav import CampNavEnv
    from camp_mujoco.planners.astar import AStarPolicy
    from camp_mujoco.planners.oracle import OraclePolicy

    layout, radio_map, config, stations, start = world
    params = RewardParams(time_penalty=epsilon)
    env = CampNavEnv(_scenario(layout, stations, config), reward_weights=(1.0, 0.0, 0.0),
                     reward_params=params)
    scen = env.scenario
    sol = solve_oracle(scen.layout, scen.radio_map, scen.radio_config, model,
                       weights=RewardWeights(1.0, 0.0, 0.0), params=params)
    pose = (start[0], start[1], start[2] * math.pi / 4 - 0.3)
    n_o, t_o, d_o, ok_o = _episode(env, OraclePolicy(env, sol), pose)
    n_a, t_a, d_a, ok_a = _episode(env, AStarPolicy(env), pose)
    env.close()
    assert ok_o and ok_a
    # always: the extra decisions are paid for by a closer goal decision (R_O >= R_A)
    assert epsilon * (n_o - n_a) <= (d_a - d_o) / env.step_length + 1e-9
    if epsilon >= 1.0:  # a decision costs more than the last decision's progress can buy
        assert abs(n_o - n_a) <= 1
        assert abs(t_o - t_a) <= 2 * 3.0  # one decision (3 s) plus the cut goal decisions


def test_default_time_cost_makes_the_oracle_creep_to_the_goal(model):
    """The counterexample to "equal to A* within one decision" at the env's epsilon = 0.05:
    a rack between start and goal, no radio terms. The oracle spends 4 more decisions than
    A* to start its goal decision just outside the tolerance (0.51 m against 0.97 m; worth
    0.46 of progress against 4 x 0.05), and still scores at least A*'s return."""
    from camp_mujoco.envs.camp_nav import CampNavEnv
    from camp_mujoco.planners.astar import AStarPolicy
    from camp_mujoco.planners.oracle import OraclePolicy

    layout = Layout(width=8.0, depth=6.0, resolution=0.5,
                    obstacles=(Box(3.5, 0.0, 4.5, 3.0, height=2.0, name="rack"),),
                    start_region=Rect(0.5, 0.5, 2.0, 2.0), goal=Goal(6.75, 1.25, 0.5),
                    robot_radius=0.4)
    stations = (BaseStation("a", 1.0, 5.0, 3.0), BaseStation("b", 7.0, 1.0, 3.0))
    config = RadioConfig(model="InF-SL", shadowing=False)
    env = CampNavEnv(_scenario(layout, stations, config), reward_weights=(1.0, 0.0, 0.0))
    sol = solve_oracle(layout, env.scenario.radio_map, config, model,
                       weights=RewardWeights(1.0, 0.0, 0.0))
    start = (1.9, 1.9, 1.5)
    n_o, t_o, d_o, _ = _episode(env, OraclePolicy(env, sol), start)
    n_a, t_a, d_a, _ = _episode(env, AStarPolicy(env), start)
    env.close()
    assert n_o - n_a >= 2 and t_o > t_a + 3.0  # more than one decision slower
    assert d_o < d_a - 0.3 and d_o > layout.goal.tolerance
    assert 0.05 * (n_o - n_a) <= d_a - d_o  # and it pays: R_O >= R_A
