"""The small interface both simulation backends implement."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from camp_mujoco.robot.params import RobotConfigError, RobotParams
from camp_mujoco.robot.tracker import HeadingTracker, validate_decision, wrap_angle
from camp_mujoco.world.layout import Layout

__all__ = ["Backend", "DecisionResult", "Pose", "TickHook"]

Pose = tuple[float, float, float]  #: (x [m], y [m], yaw [rad], yaw wrapped to [-pi, pi))

#: ``hook(tick, time_s, pose)``: called by a backend during a decision, see
#: `Backend.set_tick_hook`. ``tick`` counts control ticks since the last `Backend.reset`.
TickHook = Callable[[int, float, Pose], None]


@dataclass(frozen=True)
class DecisionResult:
    """What one heading decision did.

    Sample ``k`` of the per-tick arrays is the state at the end of control tick ``k``
    (``T`` = ``params.ticks_per_decision`` ticks, fewer if the decision ended in a collision).

    Attributes:
        pose: ground-truth pose at the end of the decision (x, y, yaw).
        positions: (T, 2) ground-truth positions [m] at each control tick.
        yaws: (T,) ground-truth headings [rad].
        times: (T,) simulation time since the last `reset` [s].
        speeds: (T,) ground-truth forward speed [m/s] (body-frame x velocity).
        yaw_rates: (T,) ground-truth yaw rate [rad/s].
        duration_s: time the decision took [s] (the fixed decision duration unless it
            ended early in a collision).
        distance_m: path length driven during the decision [m].
        collided: the robot touched a wall or shelf; the decision stopped at that tick
            and the robot was brought to rest there (it never passes through).
        odometry_pose: dead-reckoned pose from wheel encoders + gyro (MuJoCo), or None.
        v_ref, omega_ref: (T,) the tracker's Ruckig references [m/s], [rad/s].
    """

    pose: Pose
    positions: np.ndarray
    yaws: np.ndarray
    times: np.ndarray
    speeds: np.ndarray
    yaw_rates: np.ndarray
    duration_s: float
    distance_m: float
    collided: bool
    odometry_pose: Pose | None
    v_ref: np.ndarray
    omega_ref: np.ndarray

    @classmethod
    def _make(cls, pose, positions, yaws, times, speeds, yaw_rates, duration_s, distance_m,
              collided, odometry_pose, v_ref, omega_ref) -> DecisionResult:
        """Fast positional constructor (no per-field ``object.__setattr__``); same object."""
        obj = object.__new__(cls)
        obj.__dict__.update(pose=pose, positions=positions, yaws=yaws, times=times,
                            speeds=speeds, yaw_rates=yaw_rates, duration_s=duration_s,
                            distance_m=distance_m, collided=collided,
                            odometry_pose=odometry_pose, v_ref=v_ref, omega_ref=omega_ref)
        return obj


class Backend(ABC):
    """Reset to a pose, apply heading decisions, report pose and collisions.

    Every backend runs the same `HeadingTracker` (same Ruckig profiles) for the same
    `RobotParams`; only the plant differs. Decisions are rest-to-rest (see
    `camp_mujoco.sim`).
    """

    name: str = "backend"

    def __init__(self, layout: Layout, params: RobotParams | None = None,
                 seed: int | None = None) -> None:
        if not isinstance(layout, Layout):
            raise TypeError(f"layout must be a camp_mujoco.world.Layout, got {type(layout)!r}")
        self.layout = layout
        self.params = RobotParams() if params is None else params
        if not isinstance(self.params, RobotParams):
            raise TypeError(f"params must be a RobotParams, got {type(self.params)!r}")
        self.seed = seed  # the backends are deterministic; kept for API symmetry
        self.tracker = HeadingTracker(self.params)
        self.time = 0.0
        self.ticks = 0  #: control ticks since the last `reset` (``time`` = ``ticks`` x dt)
        self._pose: Pose | None = None
        self._closed = False
        self._tick_hook: TickHook | None = None
        self._tick_every = 1

    # ----------------------------------------------------------------- API
    @property
    def pose(self) -> Pose:
        """Current ground-truth pose (x, y, yaw)."""
        if self._pose is None:
            raise RuntimeError(f"{type(self).__name__}: call reset(x, y, yaw) first")
        return self._pose

    def reset(self, x: float, y: float, yaw: float = 0.0) -> Pose:
        """Place the robot at rest at a pose; raises `RobotConfigError` if the pose is not
        finite or a disc of ``layout.robot_radius`` there is in collision."""
        x, y, yaw = self._check_pose(x, y, yaw)
        self.tracker.reset()
        self.time = 0.0
        self.ticks = 0
        self._reset(x, y, yaw)
        self._pose = (x, y, yaw)
        return self._pose

    def step_decision(self, heading_rad: float, step_length_m: float) -> DecisionResult:
        """Run one decision: turn toward ``heading_rad`` and drive ``step_length_m``."""
        if self._pose is None:
            raise RuntimeError(f"{type(self).__name__}: call reset(x, y, yaw) first")
        heading, step = validate_decision(heading_rad, step_length_m)
        res = self._run_decision(heading, step)
        self._pose = res.pose
        return res

    def set_tick_hook(self, hook: TickHook | None, every: int = 1) -> None:
        """Call ``hook(tick, time_s, pose)`` inside every following decision, at the end of
        each control tick whose count since `reset` is a multiple of ``every`` (an int >= 1;
        ``every`` ticks = ``every / params.control_rate_hz`` seconds of simulated time), so
        a recorder samples the motion at a fixed simulated-time rate across decisions,
        including decisions cut short by a collision. ``time_s`` [s since reset] and
        ``pose`` (x [m], y [m], yaw [rad]) are that tick's entries of the decision's
        `DecisionResult` (``times``, ``positions``, ``yaws``), bit for bit.

        MuJoCo calls the hook while ``data`` holds that tick's physics state, so
        ``render()`` inside it shows the live state; the kinematic backend calls it after
        the decision is computed, tick by tick, with the tabulated poses. The hook must not
        change the simulation; the backend's own results do not depend on whether a hook
        is set (tested bit for bit). ``hook=None`` removes it."""
        if hook is not None and not callable(hook):
            raise TypeError(f"hook must be callable or None, got {type(hook)!r}")
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"every must be an int >= 1 [control ticks], got {every!r}")
        self._tick_hook, self._tick_every = hook, every

    def close(self) -> None:
        """Release resources (renderers; idempotent). The simulation holds nothing else, so
        a closed backend can still be reset and stepped (Gymnasium's and Stable-Baselines3's
        env checkers use an env after ``close()``)."""
        self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------ helpers
    def _check_pose(self, x: float, y: float, yaw: float) -> Pose:
        try:
            x, y, yaw = float(x), float(y), float(yaw)
        except (TypeError, ValueError):
            raise RobotConfigError(f"pose must be numbers, got ({x!r}, {y!r}, {yaw!r})") from None
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise RobotConfigError(f"pose must be finite, got ({x!r}, {y!r}, {yaw!r})")
        if bool(self.layout.in_collision(np.array([[x, y]]))[0]):
            c = float(self.layout.clearance(np.array([[x, y]]))[0])
            raise RobotConfigError(
                f"start pose ({x:.3f}, {y:.3f}) is in collision: clearance {c:.3f} m < robot "
                f"radius {self.layout.robot_radius:.3f} m (inside or touching a shelf/wall)")
        return x, y, wrap_angle(yaw)

    @abstractmethod
    def _reset(self, x: float, y: float, yaw: float) -> None: ...

    @abstractmethod
    def _run_decision(self, heading: float, step: float) -> DecisionResult:
        """One validated decision; the backend starts its tracker
        (`HeadingTracker.start_decision`) from its measured or exact-rest state."""
