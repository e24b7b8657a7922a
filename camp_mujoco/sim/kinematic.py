"""Kinematic backend: the shared tracker driving an ideal unicycle, collisions on the grid.

Each control tick the tracker's clamped wheel command, read back as body velocities
``(v, omega)``, is passed through an optional first-order lag (time constants identified
from the MuJoCo closed loop, ``lag_v_s`` / ``lag_omega_s``; 0 = none) and integrated exactly
for one tick (midpoint heading). Collision: the robot disc (``layout.robot_radius``) at the
end of each tick, looked up in the inflated occupancy grid (``layout.occupancy()``); at the
first occupied cell the decision stops at the previous (free) tick and the robot is at rest.
"""

from __future__ import annotations

import math

import numpy as np

from camp_mujoco.sim.base import Backend, DecisionResult

__all__ = ["KinematicBackend"]


class KinematicBackend(Backend):
    """Fast backend for training. Options: ``lag_v_s``, ``lag_omega_s`` [s] (default 0)."""

    name = "kinematic"

    def __init__(self, layout, params=None, seed=None, *, lag_v_s: float = 0.0,
                 lag_omega_s: float = 0.0) -> None:
        super().__init__(layout, params, seed)
        for key, val in (("lag_v_s", lag_v_s), ("lag_omega_s", lag_omega_s)):
            if not math.isfinite(val) or val < 0:
                raise ValueError(f"{key} must be a finite number >= 0, got {val!r}")
        dt = self.params.control_dt
        self._kv = 1.0 if lag_v_s == 0 else 1.0 - math.exp(-dt / lag_v_s)
        self._kw = 1.0 if lag_omega_s == 0 else 1.0 - math.exp(-dt / lag_omega_s)
        self._occ = layout.occupancy(inflate=True)
        self._inv_res = 1.0 / layout.resolution
        self._ny, self._nx = self._occ.shape
        self._v = 0.0
        self._w = 0.0

    def _reset(self, x, y, yaw) -> None:
        self._x, self._y, self._yaw = x, y, yaw
        self._v = 0.0
        self._w = 0.0

    def set_state(self, pose, v: float, omega: float, tracker_state: tuple | None = None
                  ) -> None:
        """Teleport to a moving state (used to compare one decision against MuJoCo):
        pose (x, y, yaw), body speed ``v`` [m/s], yaw rate ``omega`` [rad/s], and a
        `HeadingTracker.get_state` snapshot."""
        x, y, yaw = (float(c) for c in pose)
        self._reset(x, y, yaw)
        self._v, self._w = float(v), float(omega)
        self._pose = (x, y, yaw)
        if tracker_state is not None:
            self.tracker.set_state(tracker_state)

    def _occupied(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        ix = np.floor(xs * self._inv_res).astype(np.intp)
        iy = np.floor(ys * self._inv_res).astype(np.intp)
        outside = (ix < 0) | (iy < 0) | (ix >= self._nx) | (iy >= self._ny)
        occ = np.ones(len(xs), dtype=bool)
        inside = ~outside
        occ[inside] = self._occ[iy[inside], ix[inside]]
        return occ

    def _run_decision(self) -> DecisionResult:
        p = self.params
        n, dt = p.ticks_per_decision, p.control_dt
        tick = self.tracker.tick
        kv, kw = self._kv, self._kw
        x, y, yaw, v, w = self._x, self._y, self._yaw, self._v, self._w
        out = np.empty((n, 7))
        dist = 0.0
        duration = p.decision_duration_s
        for k in range(n):
            cmd = tick(yaw, w, dist, duration - k * dt)
            v += kv * (cmd.v - v)
            w += kw * (cmd.omega - w)
            h = yaw + 0.5 * w * dt
            x += v * dt * math.cos(h)
            y += v * dt * math.sin(h)
            yaw += w * dt
            dist += abs(v) * dt
            out[k] = (x, y, yaw, v, w, cmd.v_ref, cmd.omega_ref)
        hit = self._occupied(out[:, 0], out[:, 1])
        collided = bool(hit.any())
        if collided:
            first = int(np.argmax(hit))
            if first == 0:  # blocked at once: one sample, at rest where it stands
                out = out[:1]
                out[0, :3] = (self._x, self._y, self._yaw)
            else:
                out = out[:first]
            out[-1, 3:5] = 0.0
            self.tracker.reset()
            x, y, yaw = out[-1, 0], out[-1, 1], out[-1, 2]
            v = w = 0.0
        yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
        self._x, self._y, self._yaw, self._v, self._w = x, y, yaw, v, w
        t = self.time + dt * np.arange(1, len(out) + 1)
        self.time += dt * len(out) if collided else duration
        prev = np.vstack([[self._pose[0], self._pose[1]], out[:, :2]])
        return DecisionResult(
            pose=(float(x), float(y), float(yaw)),
            positions=out[:, :2].copy(),
            yaws=(out[:, 2] + math.pi) % (2 * math.pi) - math.pi,
            times=t,
            speeds=out[:, 3].copy(),
            yaw_rates=out[:, 4].copy(),
            duration_s=dt * len(out) if collided else duration,
            distance_m=float(np.linalg.norm(np.diff(prev, axis=0), axis=1).sum()),
            collided=collided,
            odometry_pose=None,
            v_ref=out[:, 5].copy(),
            omega_ref=out[:, 6].copy(),
        )
