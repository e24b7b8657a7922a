"""An exact, side-effect-free copy of one `CampNavEnv.step`, for planners that search.

`EnvReplica.step(state, action)` returns what ``env.step(action)`` would return from
``state`` (reward, next state, terminated) without touching the env: the same kinematic
backend (a private probe teleported to the state's pose), the same goal test (first control
tick within the tolerance, the path cut there), the same collision rule, the radio sampled
every `RADIO_STRIDE` ticks ending at the last tick, the same A3 tracker (serving cell *and*
its timers carried in the state) and the same reward functions. It is checked against the
env tick for tick in ``tests/planners/test_oracle.py`` (identical rewards and poses on the
kinematic env).

A `SimState` is ``(x, y, yaw, serving, timers)``: everything a decision's outcome depends on
(decisions are rest-to-rest, so the velocity is zero at every decision boundary).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from camp_mujoco.envs.reward import combine, reward_terms
from camp_mujoco.radio.handover import A3HandoverTracker

__all__ = ["EnvReplica", "SimState"]

_HEADINGS = tuple(a * math.pi / 4 for a in range(8))
_GOAL_MARGIN_M = 1e-9  # the env's rounding allowance of its goal pre-check


class SimState(NamedTuple):
    x: float
    y: float
    yaw: float
    serving: int
    timers: tuple[float, ...]


class EnvReplica:
    """Step a copy of a kinematic CampNav env's dynamics, radio and reward from any state.

    Args:
        env: a CampNav env (wrapped or not); its layout, radio map, A3 parameters, reward
            weights and constants, step length and robot parameters are used.
    """

    def __init__(self, env):
        from camp_mujoco.envs.camp_nav import RADIO_STRIDE
        from camp_mujoco.sim import make_backend

        u = self.env = env.unwrapped
        self.layout = u.layout
        self.radio_map = u.radio_map
        self.step_length = float(u.step_length)
        self.weights = u.reward_weights
        self.params = u.reward_params
        self.stride = RADIO_STRIDE
        radio = u.scenario.radio_config
        self._tracker = A3HandoverTracker(radio.hysteresis_db, radio.a3_offset_db,
                                          radio.time_to_trigger_s, u.radio_map.n_cells)
        self._probe = make_backend("kinematic", u.layout, params=u.robot_params)
        self.steps = 0  # decisions simulated (a cost counter)

    def state_of_env(self) -> SimState:
        """The env's current state (pose, serving cell, A3 timers)."""
        u = self.env
        x, y, yaw = u.backend.pose
        tracker = u._handover
        return SimState(float(x), float(y), float(yaw), int(tracker.serving),
                        tuple(float(t) for t in tracker.timers_s))

    def step(self, state: SimState, action: int) -> tuple[float, SimState, bool]:
        """(reward, next state, terminated) of ``action`` taken in ``state``."""
        self.steps += 1
        goal = self.layout.goal
        x0, y0, yaw0 = state.x, state.y, state.yaw
        probe = self._probe
        probe.set_pose((x0, y0, yaw0))
        t0 = probe.time
        result = probe.step_decision(_HEADINGS[action], self.step_length)
        path, times = result.positions, result.times
        d_before = math.hypot(goal.x - x0, goal.y - y0)
        hit = None
        if not d_before - result.distance_m > goal.tolerance + _GOAL_MARGIN_M:
            to_goal = np.hypot(path[:, 0] - goal.x, path[:, 1] - goal.y)
            hits = np.flatnonzero(to_goal <= goal.tolerance)
            if hits.size:
                hit = int(hits[0])
                d_after = float(to_goal[hit])
        reached = hit is not None
        collided = result.collided and not reached
        if reached:
            path, times = path[:hit + 1], times[:hit + 1]
        else:
            d_after = math.hypot(goal.x - result.pose[0], goal.y - result.pose[1])
        first = (len(path) - 1) % self.stride
        sample_times = times[first::self.stride]
        dt = np.diff(sample_times, prepend=t0)
        rsrp = self.radio_map.rsrp_at(path[first::self.stride])
        tracker = self._tracker
        tracker.serving = state.serving
        tracker.timers_s = np.array(state.timers, dtype=float)
        tracker.n_handovers = 0
        handovers, serving = tracker.update_path(rsrp, dt)
        mean_rsrp = float(rsrp[np.arange(len(dt)), serving].sum()) / len(dt)
        terms = reward_terms(distance_before=d_before, distance_after=d_after,
                             step_length=self.step_length, reached_goal=reached,
                             collided=collided, mean_rsrp_dbm=mean_rsrp, handovers=handovers,
                             params=self.params)
        x, y, yaw = result.pose
        nxt = SimState(float(x), float(y), float(yaw), int(tracker.serving),
                       tuple(float(t) for t in tracker.timers_s))
        return combine(terms, self.weights), nxt, reached or collided
