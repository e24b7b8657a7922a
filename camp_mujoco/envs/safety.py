"""An opt-in safety filter: a blocked heading is replaced by the nearest allowed one.

`SafetyFilter` wraps a CampNav env (kinematic or MuJoCo, wrapped or not). Before each
step it reads the env's action mask (`CampNavEnv.action_masks`, from the lidar only) and,
when the requested heading is blocked, executes the allowed heading nearest to it in angle
(ties: the counter-clockwise one). When no heading is allowed, the requested one is executed
unchanged; an env made with ``empty_mask="least_bad"`` has no empty mask (its least-bad
heading is then the allowed one). ``info`` gains ``safety_requested`` (the action asked for), ``safety_action``
(the one executed) and ``safety_filtered`` (True when they differ). The reward, dynamics
and observation are the env's own; a learner trained through the filter learns on the
filtered transitions (the executed action is in ``info``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

__all__ = ["SafetyFilter", "nearest_allowed"]


def nearest_allowed(action: int, mask: np.ndarray) -> int:
    """The allowed action (``mask[a] != 0``) nearest to ``action`` on the circle of
    ``len(mask)`` headings, ``action`` itself when it is allowed or when none is; ties go
    counter-clockwise (``action + k`` before ``action - k``)."""
    n = len(mask)
    if mask[action] or not np.any(mask):
        return int(action)
    for k in range(1, n // 2 + 1):
        for candidate in ((action + k) % n, (action - k) % n):
            if mask[candidate]:
                return int(candidate)
    return int(action)  # pragma: no cover - unreachable: some entry is allowed


class SafetyFilter(gym.Wrapper):
    """Replace a blocked heading by the nearest allowed one (see the module docstring)."""

    def step(self, action):
        requested = int(action)
        if not 0 <= requested < self.action_space.n or requested != action:
            raise ValueError(f"action must be an int in [0, {self.action_space.n - 1}], got "
                             f"{action!r}")
        mask = self.env.unwrapped.action_masks()
        executed = nearest_allowed(requested, mask)
        obs, reward, terminated, truncated, info = self.env.step(executed)
        info = dict(info, safety_requested=requested, safety_action=executed,
                    safety_filtered=executed != requested)
        return obs, reward, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        return self.env.unwrapped.action_masks()
