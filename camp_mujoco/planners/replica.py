"""One `CampNavEnv.step` from any state without touching the env: a thin shim over the
env's own task model (`camp_mujoco.envs.task_model.TaskModel`), for planners that search.

`EnvReplica.step(state, action)` returns what ``env.step(action)`` returns from ``state``
on the kinematic env (reward, next state, terminated): it is the same function the env
calls, so the numbers are the env's bit for bit (checked in
``tests/planners/test_oracle.py``). `EnvReplica.step_many` does the same for N
(state, action) pairs in one vectorised call.

A `SimState` is ``(x, y, yaw, serving, timers, time_s)``: everything a decision's outcome
depends on (decisions are rest-to-rest, so the velocity is zero at every decision
boundary; the time only rounds the radio samples' durations).
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from camp_mujoco.envs.task_model import TaskState

__all__ = ["EnvReplica", "SimState"]


class SimState(NamedTuple):
    x: float
    y: float
    yaw: float
    serving: int
    timers: tuple[float, ...]
    time_s: float = 0.0


class EnvReplica:
    """Step the task model of a CampNav env (wrapped or not) from any `SimState`.

    Args:
        env: a CampNav env; its `TaskModel` (layout, radio map, A3 parameters, reward,
            step length, robot parameters) is used. On the MuJoCo env the model's motion
            is the kinematic one (a model of the physics, not the physics).
    """

    def __init__(self, env):
        self.env = env.unwrapped
        self.model = self.env.model
        self.steps = 0  # decisions simulated (a cost counter)

    def state_of_env(self) -> SimState:
        """The env's current state (pose, serving cell, A3 timers, time)."""
        s = self.env.task_state
        return SimState(float(s.x[0]), float(s.y[0]), float(s.yaw[0]), int(s.serving[0]),
                        tuple(float(t) for t in s.timers[0]), float(s.time_s[0]))

    @staticmethod
    def _batch(states: Sequence[SimState]) -> TaskState:
        return TaskState(np.array([s.x for s in states], dtype=float),
                         np.array([s.y for s in states], dtype=float),
                         np.array([s.yaw for s in states], dtype=float),
                         np.array([s.time_s for s in states], dtype=float),
                         np.array([s.serving for s in states], dtype=np.intp),
                         np.array([s.timers for s in states], dtype=float))

    def step_many(self, states: Sequence[SimState], actions: Sequence[int]
                  ) -> tuple[np.ndarray, list[SimState], np.ndarray]:
        """(rewards (N,), next states, terminated (N,)) of N (state, action) pairs."""
        self.steps += len(states)
        nxt, out = self.model.step(self._batch(states), np.asarray(actions, dtype=np.intp))
        timers = nxt.timers.tolist()
        states_out = [SimState(x, y, yaw, s, tuple(t), time_s) for x, y, yaw, s, t, time_s in
                      zip(nxt.x.tolist(), nxt.y.tolist(), nxt.yaw.tolist(),
                          nxt.serving.tolist(), timers, nxt.time_s.tolist())]
        return out.reward, states_out, out.reached | out.collided

    def step(self, state: SimState, action: int) -> tuple[float, SimState, bool]:
        """(reward, next state, terminated) of ``action`` taken in ``state``."""
        rewards, states, done = self.step_many([state], [action])
        return float(rewards[0]), states[0], bool(done[0])
