"""The Ruckig-smoothed heading tracker shared by both simulation backends.

One *decision* is a heading ``psi*`` [rad] and a step length ``L`` [m]; it lasts a fixed
``params.decision_duration_s`` (1.0 s = 50 ticks at 50 Hz by default). Every control tick
the tracker turns measurements (heading and yaw rate from the gyro, distance from the
encoders) into wheel speed targets:

1. heading loop (closed on the measured heading):
   ``e = wrap(psi* - psi)``,
   ``omega_des = sign(e) * min(max_yaw_rate, heading_gain * |e|,
   sqrt(2 * brake_fraction * max_yaw_accel * |e|))`` (the square-root term keeps the
   target reachable without overshoot under the acceleration limit);
2. forward speed: ``v_des = max_speed * max(0, cos e) ** heading_slowdown``, paced so that
   the remaining distance is covered in the remaining decision time
   (``v_des <= (L - s) / t_left``), and zero once ``s >= L`` ("stops after L metres"); a
   robot that keeps receiving decisions keeps its speed across decision boundaries;
   ``v_des`` is also reduced so that ``|v| + |omega| * B/2`` fits the wheel-speed limit
   (turning has priority);
3. Ruckig's velocity interface smooths ``(v_des, omega_des)`` into references
   ``(v_ref, omega_ref)`` under max acceleration and max jerk (two independent DoFs,
   re-planned every tick; targets are clamped to the velocity limits here, since Ruckig
   does not enforce ``max_velocity`` in velocity mode);
4. yaw-rate feedback on the gyro: ``omega_cmd = omega_ref + yaw_rate_gain *
   (omega_ref - omega_gyro)``;
5. skid-steer inverse kinematics with the calibrated effective track
   ``B = track * track_multiplier``: ``w_{l,r} = (v_ref -/+ omega_cmd * B / 2) / r``,
   clamped (ratio preserved) to ``max_wheel_speed``.

`TickCommand.v` and `.omega` are the body velocities those clamped wheel speeds mean under
the same kinematics; the kinematic backend integrates them, the MuJoCo backend sends the
wheel speeds to its velocity actuators.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig
from ruckig import Synchronization

from camp_mujoco.robot.params import RobotConfigError, RobotParams

__all__ = ["HeadingTracker", "TickCommand", "wrap_angle", "validate_decision"]

TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


def validate_decision(heading_rad: float, step_length_m: float) -> tuple[float, float]:
    """Check a decision; returns it as floats or raises `RobotConfigError`."""
    try:
        h = float(heading_rad)
        s = float(step_length_m)
    except (TypeError, ValueError):
        raise RobotConfigError(
            f"decision must be numbers, got heading={heading_rad!r}, step={step_length_m!r}"
        ) from None
    if not math.isfinite(h):
        raise RobotConfigError(f"heading_rad must be finite, got {heading_rad!r}")
    if not math.isfinite(s) or s <= 0.0:
        raise RobotConfigError(f"step_length_m must be a finite number > 0, got {step_length_m!r}")
    return h, s


class TickCommand(NamedTuple):
    """One control tick's output (a NamedTuple: cheap to build 50 times per decision)."""

    wheel_left: float  #: left wheel speed target [rad/s]
    wheel_right: float  #: right wheel speed target [rad/s]
    v: float  #: body forward speed those wheel targets mean [m/s]
    omega: float  #: body yaw rate those wheel targets mean [rad/s]
    v_ref: float  #: Ruckig forward-speed reference [m/s]
    omega_ref: float  #: Ruckig yaw-rate reference [rad/s]
    a_ref: float  #: Ruckig forward acceleration [m/s^2]


class HeadingTracker:
    """Stateful tracker; one instance per robot. See the module docstring for the law."""

    def __init__(self, params: RobotParams) -> None:
        self.params = p = params
        self._dt = p.control_dt
        self._half_b = 0.5 * p.effective_track
        self._r = p.wheel_radius
        self._wmax = p.max_wheel_speed
        self._vwheel_max = p.max_wheel_speed * p.wheel_radius
        self._omega_brake = 2.0 * p.brake_fraction * p.max_yaw_accel
        self._otg = Ruckig(2, self._dt)
        self._inp = InputParameter(2)
        self._out = OutputParameter(2)
        inp = self._inp
        inp.control_interface = ControlInterface.Velocity
        inp.synchronization = Synchronization.No
        inp.max_velocity = [p.max_speed, p.max_yaw_rate]
        inp.max_acceleration = [p.max_accel, p.max_yaw_accel]
        inp.max_jerk = [p.max_jerk, p.max_yaw_jerk]
        self.reset()

    def reset(self) -> None:
        """Robot at rest: references and their accelerations zero."""
        inp = self._inp
        inp.current_position = [0.0, 0.0]
        inp.current_velocity = [0.0, 0.0]
        inp.current_acceleration = [0.0, 0.0]
        inp.target_velocity = [0.0, 0.0]
        inp.target_acceleration = [0.0, 0.0]
        self._v_ref = 0.0
        self._omega_ref = 0.0
        self._a_ref = 0.0
        self.heading = 0.0
        self.step_length = 1.0

    def start_decision(self, heading_rad: float, step_length_m: float) -> None:
        """Set the next decision (validated; raises `RobotConfigError`)."""
        self.heading, self.step_length = validate_decision(heading_rad, step_length_m)

    def tick(self, yaw: float, yaw_rate: float, distance: float, time_left: float
             ) -> TickCommand:
        """One control tick.

        Args:
            yaw: measured heading [rad] (gyro-integrated in MuJoCo).
            yaw_rate: measured yaw rate [rad/s] (gyro).
            distance: distance driven since the decision started [m] (encoders).
            time_left: decision time remaining at the start of this tick [s] (> 0).
        """
        p = self.params
        e = (self.heading - yaw + math.pi) % TWO_PI - math.pi
        ae = abs(e)
        w_des = min(p.max_yaw_rate, p.heading_gain * ae, math.sqrt(self._omega_brake * ae))
        if e < 0.0:
            w_des = -w_des
        remaining = self.step_length - distance
        if remaining <= 0.0:
            v_des = 0.0
        else:
            c = math.cos(e)
            v_des = p.max_speed * (c ** p.heading_slowdown if c > 0.0 else 0.0)
            pace = remaining / max(time_left, self._dt)
            if pace < v_des:
                v_des = pace
            room = self._vwheel_max - abs(w_des) * self._half_b
            if room < v_des:
                v_des = max(room, 0.0)
        inp, out = self._inp, self._out
        inp.target_velocity = [v_des, w_des]
        res = self._otg.update(inp, out)
        if res != Result.Working and res != Result.Finished:  # pragma: no cover - guarded
            raise RuntimeError(f"Ruckig update failed: {res}")
        out.pass_to_input(inp)
        v_ref, w_ref = out.new_velocity
        a_ref = out.new_acceleration[0]
        w_cmd = w_ref + p.yaw_rate_gain * (w_ref - yaw_rate)
        r, hb = self._r, self._half_b
        wl = (v_ref - w_cmd * hb) / r
        wr = (v_ref + w_cmd * hb) / r
        m = max(abs(wl), abs(wr))
        if m > self._wmax:
            k = self._wmax / m
            wl *= k
            wr *= k
        return TickCommand(wl, wr, 0.5 * r * (wl + wr), r * (wr - wl) / (2.0 * hb),
                           v_ref, w_ref, a_ref)

    def get_state(self) -> tuple:
        """Opaque copy of the internal state (Ruckig references, decision)."""
        inp = self._inp
        return (tuple(inp.current_velocity), tuple(inp.current_acceleration),
                self.heading, self.step_length)

    def set_state(self, state: tuple) -> None:
        """Restore a state from `get_state` (possibly of another tracker)."""
        vel, acc, self.heading, self.step_length = state
        self._inp.current_velocity = list(vel)
        self._inp.current_acceleration = list(acc)

    @property
    def reference(self) -> tuple[float, float, float]:
        """Current Ruckig state ``(v_ref, omega_ref, a_ref)``."""
        v, w = self._inp.current_velocity
        return v, w, self._inp.current_acceleration[0]
