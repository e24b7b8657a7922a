"""The Ruckig-smoothed heading tracker shared by both simulation backends.

One *decision* is a heading ``psi*`` [rad] and a step length ``L`` [m]; it lasts a fixed
``params.decision_duration_s`` (3.0 s = 150 ticks at 50 Hz by default) and is
**rest-to-rest**: it starts from the measured state (at rest, up to the small residual
velocities real physics leaves) and the tracker brings the robot to rest, heading loop
settled (omega -> 0), by the end. Why: the planner's state is the position (x, y) only;
with speed carried from one decision to the next the outcome of a decision would depend on
hidden velocity (the MDP would not be Markov in (x, y)). Rest-to-rest, the outcome depends
only on the start pose and the heading change, which is exactly the transition model a
map-aware planner (value iteration over position x previous heading) can use, and it lets
the kinematic backend tabulate the closed loop (`camp_mujoco.sim.kinematic`).

Every control tick the tracker turns measurements (heading and yaw rate from the gyro,
distance from the encoders) into wheel speed targets. With ``a_b = brake_fraction *
max_accel``, ``j = max_jerk``, ``t_left`` the decision time remaining at the start of the
tick and ``t_stop = t_left - rest_margin_s - dt`` (the references must be zero
``rest_margin_s`` before the end, so the plant's own lag settles too):

1. heading loop (closed on the measured heading):
   ``e = wrap(psi* - psi)``,
   ``omega_des = sign(e) * min(max_yaw_rate, heading_gain * |e|,
   sqrt(2 * brake_fraction * max_yaw_accel * |e|),
   brake_fraction * max_yaw_accel * max(0, t_stop - max_yaw_accel / max_yaw_jerk))``
   (the square-root term keeps the target reachable without overshoot under the
   acceleration limit; the last term lets the yaw rate reach 0 before the end, so a large
   turn (about 150-180 deg) may end at rest short of ``psi*``);
2. forward speed, planned on the Ruckig reference ``(s_ref, v_ref, a_ref)`` of this
   decision (``s_ref`` = reference distance since the decision started):
   ``v_des = min(max_speed * max(0, cos e) ** heading_slowdown, v_stop(r), a_b * max(0,
   t_stop - max_accel / j))`` with ``r = L - s_ref - v_ref * dt - (v_ref * a_ref / j +
   a_ref^3 / (3 j^2) if a_ref > 0)`` (the remaining distance less what the reference still
   covers this tick and while its acceleration ramps down) and ``v_stop(r)`` the largest
   speed from which a jerk-limited stop at deceleration ``a_b`` fits in ``r``:
   ``v^2 / (2 a_b) + v a_b / (2 j) = r``. ``v_des = 0`` once ``s_ref >= L`` or the encoder
   distance reaches ``L``. The wheels follow the reference, so the robot covers ``L``
   (+- a few mm, measured) when the heading change is small (up to ~45 deg); a larger turn
   costs time (forward speed is scaled by cos e) and the time term then stops the robot
   short of ``L``. ``v_des`` is also reduced so that ``|v| + |omega| * B/2`` fits the
   wheel-speed limit (turning has priority);
3. Ruckig's velocity interface smooths ``(v_des, omega_des)`` into references
   ``(v_ref, omega_ref)`` under max acceleration and max jerk (two independent DoFs,
   re-planned every tick; targets are clamped to the velocity limits here, since Ruckig
   does not enforce ``max_velocity`` in velocity mode). `start_decision` sets the Ruckig
   state to the measured ``(v, omega)`` with zero acceleration and ``s_ref = 0``;
4. yaw-rate feedback on the gyro: ``omega_cmd = omega_ref + yaw_rate_gain *
   (omega_ref - omega_gyro)``;
5. skid-steer inverse kinematics with the calibrated effective track
   ``B = track * track_multiplier``: ``w_{l,r} = (v_ref -/+ omega_cmd * B / 2) / r``,
   clamped (ratio preserved) to ``max_wheel_speed``.

Measured outcomes (1 m step, numbers in ``models/husky/README.md``): 0 and 45 deg heading
changes cover the full step and are at rest after about 2.5-2.8 s; 90 deg covers about
0.8 m, 180 deg about 0.25 m, ending about 12 deg short of the heading.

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


def wrap_angle(a):
    """Wrap an angle [rad] to [-pi, pi): a float, or a numpy array element-wise (the one
    angle wrap of the package; the same floating-point operations everywhere, so wrapped
    poses agree bit for bit)."""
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
        self._yaw_brake = p.brake_fraction * p.max_yaw_accel
        self._a_b = p.brake_fraction * p.max_accel
        self._j = p.max_jerk
        self._c2 = self._a_b * self._a_b / p.max_jerk
        self._t_yaw = p.rest_margin_s + self._dt + p.max_yaw_accel / p.max_yaw_jerk
        self._t_fwd = p.rest_margin_s + self._dt + p.max_accel / p.max_jerk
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

    def start_decision(self, heading_rad: float, step_length_m: float, v0: float = 0.0,
                       omega0: float = 0.0) -> None:
        """Set the next decision (validated; raises `RobotConfigError`) and start the Ruckig
        references from the measured body speed ``v0`` [m/s] and yaw rate ``omega0``
        [rad/s] (0 = at rest) with zero acceleration; the reference distance restarts at 0."""
        self.heading, self.step_length = validate_decision(heading_rad, step_length_m)
        v0, omega0 = float(v0), float(omega0)
        if not (math.isfinite(v0) and math.isfinite(omega0)):
            raise RobotConfigError(f"start velocity must be finite, got ({v0!r}, {omega0!r})")
        inp = self._inp
        inp.current_position = [0.0, 0.0]
        inp.current_velocity = [v0, omega0]
        inp.current_acceleration = [0.0, 0.0]

    def tick(self, yaw: float, yaw_rate: float, distance: float, time_left: float
             ) -> TickCommand:
        """One control tick.

        Args:
            yaw: measured heading [rad] (gyro-integrated in MuJoCo).
            yaw_rate: measured yaw rate [rad/s] (gyro).
            distance: distance driven since the decision started [m] (encoders; once it
                reaches the step length the forward target is 0).
            time_left: decision time remaining at the start of this tick [s] (> 0).
        """
        p = self.params
        inp, out = self._inp, self._out
        e = wrap_angle(self.heading - yaw)
        ae = abs(e)
        w_des = min(p.max_yaw_rate, p.heading_gain * ae, math.sqrt(self._omega_brake * ae),
                    self._yaw_brake * max(0.0, time_left - self._t_yaw))
        if e < 0.0:
            w_des = -w_des
        s_ref = inp.current_position[0]
        remaining = self.step_length - s_ref
        if remaining <= 0.0 or distance >= self.step_length:
            v_des = 0.0
        else:
            c = math.cos(e)
            v_des = p.max_speed * (c ** p.heading_slowdown if c > 0.0 else 0.0)
            v_ref = inp.current_velocity[0]
            a_ref = inp.current_acceleration[0]
            j = self._j
            r = remaining - v_ref * self._dt
            if a_ref > 0.0:
                r -= v_ref * a_ref / j + a_ref ** 3 / (3.0 * j * j)
            if r <= 0.0:
                v_des = 0.0
            else:
                c2 = self._c2
                v_stop = 0.5 * (math.sqrt(c2 * c2 + 8.0 * self._a_b * r) - c2)
                v_time = self._a_b * max(0.0, time_left - self._t_fwd)
                v_des = min(v_des, v_stop, v_time)
            room = self._vwheel_max - abs(w_des) * self._half_b
            if room < v_des:
                v_des = max(room, 0.0)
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
        return (tuple(inp.current_position), tuple(inp.current_velocity),
                tuple(inp.current_acceleration), self.heading, self.step_length)

    def set_state(self, state: tuple) -> None:
        """Restore a state from `get_state` (possibly of another tracker)."""
        pos, vel, acc, self.heading, self.step_length = state
        self._inp.current_position = list(pos)
        self._inp.current_velocity = list(vel)
        self._inp.current_acceleration = list(acc)

    @property
    def reference(self) -> tuple[float, float, float]:
        """Current Ruckig state ``(v_ref, omega_ref, a_ref)``."""
        v, w = self._inp.current_velocity
        return v, w, self._inp.current_acceleration[0]
