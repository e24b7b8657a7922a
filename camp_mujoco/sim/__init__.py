"""Simulation backends behind one small interface.

``make_backend(name, layout, ...)`` returns a `Backend`:

- ``backend.reset(x, y, yaw)``: place the robot at rest (raises `RobotConfigError` if the
  pose is in collision or not finite);
- ``backend.step_decision(heading_rad, step_length_m) -> DecisionResult``: one decision of
  fixed duration ``params.decision_duration_s`` (1.0 s = 50 ticks at 50 Hz);
- ``backend.pose``, ``backend.time``, ``backend.params``, ``backend.close()``;
- MuJoCo only: ``backend.render(camera, width, height)``, ``backend.odometry_pose``,
  ``backend.model`` / ``backend.data``.

Backends: ``"kinematic"`` (`KinematicBackend`, fast unicycle, occupancy-grid collisions)
and ``"mujoco"`` (`MujocoBackend`, Husky physics in the generated warehouse).
"""

from __future__ import annotations

from camp_mujoco.robot.params import RobotConfigError, RobotParams
from camp_mujoco.sim.base import Backend, DecisionResult

__all__ = ["Backend", "DecisionResult", "make_backend", "BACKENDS", "KINEMATIC_LAG"]

BACKENDS = ("kinematic", "mujoco")

#: First-order lags [s] of (v, omega) identified from the MuJoCo closed loop; the kinematic
#: backend uses them by default (see benchmarks/calibrate_husky.py).
KINEMATIC_LAG = {"lag_v_s": 0.1, "lag_omega_s": 0.06}


def make_backend(name: str, layout, *, base_stations=(), radio_map=None,
                 params: RobotParams | None = None, seed: int | None = None, **opts) -> Backend:
    """Create a backend by name (``"kinematic"`` or ``"mujoco"``).

    ``base_stations`` and ``radio_map`` only affect the MuJoCo scene (markers and floor
    texture). Unknown ``opts`` raise ``TypeError``.
    """
    if name == "kinematic":
        from camp_mujoco.sim.kinematic import KinematicBackend

        kw = dict(KINEMATIC_LAG)
        kw.update(opts)
        return KinematicBackend(layout, params, seed, **kw)
    if name == "mujoco":
        from camp_mujoco.sim.mujoco_backend import MujocoBackend

        return MujocoBackend(layout, params, seed, base_stations=base_stations,
                             radio_map=radio_map, **opts)
    raise ValueError(f"unknown backend {name!r}; choose one of {BACKENDS}")
