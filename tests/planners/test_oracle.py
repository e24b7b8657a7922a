"""The NDT oracle: value iteration is optimal on its MDP (brute force), and it plans well."""

import math

import numpy as np
import pytest

from camp_mujoco.envs.reward import RewardParams, RewardWeights
from camp_mujoco.planners.decision_model import DecisionModel
from camp_mujoco.planners.oracle import oracle_mdp, solve_oracle
from camp_mujoco.radio import BaseStation, RadioConfig, RadioMap
from camp_mujoco.world import Box, Goal, Layout, Rect


@pytest.fixture(scope="module")
def model():
    return DecisionModel.from_backend()


def _small_world(obstacles=()):
    layout = Layout(width=6.0, depth=5.0, resolution=0.25, obstacles=tuple(obstacles),
                    start_region=Rect(0.5, 0.5, 1.5, 1.5), goal=Goal(5.0, 1.2, 0.5),
                    robot_radius=0.4)
    stations = (BaseStation("west", 0.5, 4.5, 3.0), BaseStation("east", 5.5, 0.5, 3.0))
    config = RadioConfig(model="InF-SL", shadowing=False, hysteresis_db=1.0,
                         time_to_trigger_s=0.0)
    return layout, RadioMap.build(layout, stations, config, seed=0), config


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


def test_value_iteration_equals_brute_force(model):
    rack = Box(2.6, 0.0, 3.4, 2.0, height=2.0, name="rack")
    layout, radio_map, config = _small_world([rack])
    reward, nxt, terminal = oracle_mdp(layout, radio_map, config, model)
    sol = solve_oracle(layout, radio_map, config, model)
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
    # at least 3 full steps before the goal tolerance can be reached (3.9 m away, 0.5 m tol)
    assert n >= 3 and total <= 100.0 + d0 - 3 * eps


def test_terminal_rewards_are_exactly_goal_or_collision(model):
    rack = Box(2.6, 0.0, 3.4, 2.0, height=2.0, name="rack")
    layout, radio_map, config = _small_world([rack])
    reward, _, terminal = oracle_mdp(layout, radio_map, config, model,
                                     weights=RewardWeights(1.0, 0.0, 0.0))
    values = np.unique(reward[terminal])
    np.testing.assert_array_equal(values, [-100.0, 100.0])
