"""Local sensing of a CampNav env: one lidar scan and one action mask per decision.

`LocalSensing` ties a backend's lidar (`camp_mujoco.sim.lidar.make_lidar`), the range noise
(`camp_mujoco.world.lidar.add_noise`, drawn from the env's seeded ``np_random``) and an
`ActionMasker` together, and caches both for the current decision: the env calls
`invalidate` when the robot moves (reset, step), and `scan` / `mask` compute at most once
per decision, so the noise drawn (and hence every later draw of the env's generator) does
not depend on how often they are read.
"""

from __future__ import annotations

import numpy as np

from camp_mujoco.envs.action_mask import ActionMasker
from camp_mujoco.world.lidar import LidarParams, add_noise

__all__ = ["LocalSensing", "DEFAULT_MASK_MARGIN_M"]

#: Default extra clearance of the action mask [m] (see `camp_mujoco.envs.action_mask`).
DEFAULT_MASK_MARGIN_M = 0.05
#: What the mask is when every heading is blocked: all zeros, or the least-bad heading(s).
EMPTY_MASK_MODES = ("zeros", "least_bad")


class LocalSensing:
    """The lidar of ``backend`` and the action mask built on its scans.

    Args:
        backend: a `camp_mujoco.sim.Backend` (its lidar is created on first use).
        lidar: the lidar's parameters.
        headings: (A,) action headings [rad].
        step_length: decision length [m].
        margin: the mask's extra clearance [m] (beyond the beam-gap allowance);
            ``3 * lidar.noise_std`` is added to it.
        empty_mask: one of `EMPTY_MASK_MODES`: when every heading is blocked, an all-zero
            mask (``"zeros"``) or the heading(s) of largest clearance (``"least_bad"``,
            `ActionMasker.mask`).
    """

    def __init__(self, backend, lidar: LidarParams, headings, step_length: float,
                 margin: float = DEFAULT_MASK_MARGIN_M, empty_mask: str = "zeros") -> None:
        if empty_mask not in EMPTY_MASK_MODES:
            raise ValueError(f"empty_mask must be one of {EMPTY_MASK_MODES}, got {empty_mask!r}")
        self.least_bad = empty_mask == "least_bad"
        self.backend = backend
        self.params = LidarParams.from_value(lidar)
        layout = backend.layout
        grid = layout.resolution
        self.masker = ActionMasker(backend.params, step_length, self.params, headings,
                                   layout.robot_radius,
                                   margin=float(margin) + 3.0 * self.params.noise_std,
                                   grid_resolution=grid)
        self._lidar = None
        self._scan: np.ndarray | None = None
        self._mask: np.ndarray | None = None

    def bind(self, backend) -> None:
        """Move the lidar to ``backend``, a rebuilt backend of the same scene (the env
        rebuilds a closed MuJoCo backend and replays the episode to the same pose, so the
        cached scan and mask stay valid)."""
        self.backend = backend
        self._lidar = None

    def invalidate(self) -> None:
        """The robot moved: forget the cached scan and mask."""
        self._scan = None
        self._mask = None

    def scan(self, rng: np.random.Generator, copy: bool = True) -> np.ndarray:
        """(B,) measured ranges [m] at the current pose (noise from ``rng``); a copy unless
        ``copy=False`` (then the cached array itself: do not modify it)."""
        if self._scan is None:
            if self._lidar is None:
                from camp_mujoco.sim.lidar import make_lidar

                self._lidar = make_lidar(self.backend, self.params)
            self._scan = add_noise(self._lidar.scan(), self.params, rng)
        return self._scan.copy() if copy else self._scan

    def mask(self, rng: np.random.Generator) -> np.ndarray:
        """int8 (A,) action mask of the current decision (from `scan`); a copy."""
        if self._mask is None:
            ranges = self.scan(rng, copy=False)
            self._mask = self.masker.mask(self.backend.pose, ranges, self.least_bad)
        return self._mask.copy()
