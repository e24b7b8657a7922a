"""Husky robot parameters: geometry, limits, control timing and calibrated constants.

Every number the tracker, the backends and the MJCF share lives in one frozen dataclass,
`RobotParams`. Construction validates each field and raises `RobotConfigError` naming the
field and the offending value. Derivations are in ``models/husky/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

__all__ = ["RobotConfigError", "RobotParams", "DEFAULT_PARAMS"]


class RobotConfigError(ValueError):
    """A robot parameter, decision or pose is invalid (the message names it)."""


def _positive(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise RobotConfigError(f"RobotParams.{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class RobotParams:
    """Parameters of the Husky-like base and of its heading tracker.

    Geometry (Clearpath Husky A200 public numbers):

    Attributes:
        mass: total mass [kg] (chassis 46.034 + 4 wheels x 2.637).
        wheel_radius: [m].
        track: distance between left and right wheel centres [m].
        wheelbase: distance between front and rear axles [m].
        length, width: footprint [m] (used for the MuJoCo collision box).
        robot_radius: radius of the disc bounding the footprint [m]
            (half-diagonal of 0.99 x 0.67 m = 0.598 m).
        track_multiplier: calibrated effective-track factor for skid-steer inverse
            kinematics in MuJoCo (``benchmarks/calibrate_husky.py``); the real robot's ROS
            value (1.875) does not transfer.

    Limits (the Ruckig profile enforces acceleration and jerk; velocity targets are clamped):

    Attributes:
        max_speed: [m/s]; max_accel: [m/s^2]; max_jerk: [m/s^3].
        max_yaw_rate: [rad/s]; max_yaw_accel: [rad/s^2]; max_yaw_jerk: [rad/s^3].
        max_wheel_speed: wheel speed command clamp [rad/s] (MJCF ctrlrange).

    Tracker:

    Attributes:
        control_rate_hz: tracker tick rate [Hz] (50 Hz: one tick = 20 ms).
        decision_duration_s: fixed duration of one heading decision [s]
            (3.0 s = 150 ticks); an environment's render_fps is its inverse. Decisions are
            rest-to-rest: the tracker brings the robot to rest within this time.
        rest_margin_s: the tracker plans v and omega to reach zero this long before the
            decision ends [s] (>= 0, < decision_duration_s), so the plant's own lag has
            settled by the end (see `HeadingTracker`).
        heading_gain: proportional heading gain [1/s] (omega_des = gain * heading error,
            clipped, and limited by sqrt(2 * brake_fraction * max_yaw_accel * |error|)).
        yaw_rate_gain: feedback gain on the gyro yaw-rate error [-] added to the reference.
        brake_fraction: fraction of max_yaw_accel (heading loop) and of max_accel (forward
            stop) the tracker plans to brake with [-]; the rest is headroom for Ruckig's
            jerk-limited transitions.
        heading_slowdown: forward speed is scaled by max(0, cos(error)) ** heading_slowdown.
        physics_timestep: MuJoCo timestep [s] (implicitfast).
    """

    # geometry
    mass: float = 56.582
    wheel_radius: float = 0.1651
    track: float = 0.555
    wheelbase: float = 0.512
    length: float = 0.99
    width: float = 0.67
    robot_radius: float = 0.6
    track_multiplier: float = 2.249
    # limits
    max_speed: float = 1.0
    max_accel: float = 1.0
    max_jerk: float = 4.0
    max_yaw_rate: float = 1.5
    max_yaw_accel: float = 3.0
    max_yaw_jerk: float = 15.0
    max_wheel_speed: float = 7.0
    # tracker
    control_rate_hz: float = 50.0
    decision_duration_s: float = 3.0
    rest_margin_s: float = 0.2
    heading_gain: float = 3.0
    yaw_rate_gain: float = 0.5
    brake_fraction: float = 0.7
    heading_slowdown: float = 1.0
    physics_timestep: float = 0.002

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("yaw_rate_gain", "heading_slowdown", "rest_margin_s"):
                if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                    raise RobotConfigError(
                        f"RobotParams.{f.name} must be a finite number >= 0, got {value!r}")
                continue
            _positive(f.name, value)
        if self.brake_fraction > 1.0:
            raise RobotConfigError(
                f"RobotParams.brake_fraction must be in (0, 1], got {self.brake_fraction!r}")
        if self.rest_margin_s >= self.decision_duration_s:
            raise RobotConfigError(
                f"RobotParams.rest_margin_s={self.rest_margin_s!r} must be < "
                f"decision_duration_s={self.decision_duration_s!r}")
        ticks = self.decision_duration_s * self.control_rate_hz
        if abs(ticks - round(ticks)) > 1e-9 or round(ticks) < 1:
            raise RobotConfigError(
                "RobotParams.decision_duration_s * control_rate_hz must be a whole number of "
                f"ticks >= 1, got {self.decision_duration_s!r} * {self.control_rate_hz!r}")
        sub = self.control_dt / self.physics_timestep
        if abs(sub - round(sub)) > 1e-6 or round(sub) < 1:
            raise RobotConfigError(
                "RobotParams.physics_timestep must divide the control period "
                f"1/control_rate_hz = {self.control_dt!r} s, got {self.physics_timestep!r}")
        if self.max_wheel_speed < self.max_speed / self.wheel_radius:
            raise RobotConfigError(
                f"RobotParams.max_wheel_speed={self.max_wheel_speed!r} rad/s cannot reach "
                f"max_speed={self.max_speed!r} m/s (needs {self.max_speed / self.wheel_radius:.2f})")

    # ------------------------------------------------------------- derived
    @property
    def control_dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate_hz

    @property
    def ticks_per_decision(self) -> int:
        """Control ticks in one decision."""
        return int(round(self.decision_duration_s * self.control_rate_hz))

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return int(round(self.control_dt / self.physics_timestep))

    @property
    def effective_track(self) -> float:
        """Track used by the skid-steer inverse kinematics [m]."""
        return self.track * self.track_multiplier

    def replace(self, **changes: float) -> RobotParams:
        """A copy with some fields changed (validated); unknown names raise."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise RobotConfigError(f"unknown RobotParams field(s): {', '.join(unknown)}")
        return replace(self, **changes)


DEFAULT_PARAMS = RobotParams()
