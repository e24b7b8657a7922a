"""Simulation backends behind one small interface.

``make_backend(name, layout, *, base_stations=(), radio_map=None, params=None, seed=None,
**opts)`` returns a `Backend`:

- ``backend.reset(x, y, yaw)``: place the robot at rest; raises `RobotConfigError` if the
  pose is not finite or a disc of ``layout.robot_radius`` there is in collision;
- ``backend.step_decision(heading_rad, step_length_m) -> DecisionResult``: one decision;
- ``backend.set_tick_hook(hook, every)``: ``hook(tick, time_s, pose)`` at every
  ``every``-th control tick inside decisions (MuJoCo: while the physics state is live, so
  a recorder can render there; the results are the same with or without it);
- ``backend.pose`` (x, y, yaw), ``backend.time`` [s since reset], ``backend.ticks``
  (control ticks since reset), ``backend.params``,
  ``backend.close()`` (releases the renderers; the backend stays usable; also a context
  manager);
- MuJoCo only: ``backend.render(camera="follow"|"top_down"|"overview", width=640,
  height=480)`` -> (H, W, 3) uint8 RGB (cached `mujoco.Renderer`, closed by ``close()``),
  ``backend.save_png(path, camera)``, ``backend.odometry_pose``, ``backend.warnings()``,
  ``backend.obstacle_contacts()``, ``backend.model`` / ``backend.data``.

Decision semantics (both backends, same `HeadingTracker`): a decision lasts exactly
``params.decision_duration_s`` = 3.0 s = 150 control ticks at 50 Hz and is REST-TO-REST:
it starts from the measured state (MuJoCo:
the small residual velocities left by physics; kinematic: exact zero) and the tracker
brings the robot to rest, omega -> 0, by the end (references zero ``rest_margin_s`` =
0.2 s before it). Rationale: the learner's state is the position (x, y) only; with speed
carried across decisions the outcome would depend on hidden velocity (not Markov in
(x, y)); rest-to-rest, it depends only on the start pose and the heading change, which is
also the transition model of a map-aware planner over (position, previous heading), and it
lets the kinematic backend tabulate the closed loop. The robot turns toward the heading and
drives forward (speed scaled by ``cos(heading error)``), stopping after ``step_length_m``:
0-45 deg heading changes cover the full 1 m step; larger turns cost time and cover less
(90 deg ~0.7-0.8 m, 180 deg ~0.25 m, ending ~12 deg short of the heading), always ending at
rest. A collision ends the decision early at that tick (``collided=True``, the
robot is brought to rest where it touched; it never passes through): MuJoCo detects it
from contacts of the robot with wall/shelf geoms, the kinematic backend from the robot
disc on the inflated occupancy grid (conservative: the disc of radius 0.6 m bounds the
0.99 x 0.67 m box). After a MuJoCo collision the box rests against the obstacle and turning
in place sweeps its corners into it; environments end the episode on a collision.

Backends: ``"kinematic"`` (`KinematicBackend`: the exact closed loop (ideal unicycle +
identified lags) tabulated over the heading error in 0.5 deg bins, O(1) per decision;
``exact=True`` runs the per-tick loop) and ``"mujoco"`` (`MujocoBackend`: Husky physics in the generated warehouse,
~15 decisions/s). ``seed`` is accepted for symmetry; both backends are deterministic.
Numbers: ``benchmarks/results/physics_throughput.md``.
"""

from __future__ import annotations

from camp_mujoco.robot.params import RobotConfigError, RobotParams
from camp_mujoco.sim.base import Backend, DecisionResult

__all__ = ["Backend", "DecisionResult", "make_backend", "BACKENDS", "KINEMATIC_LAG",
           "RobotConfigError", "RobotParams"]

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
