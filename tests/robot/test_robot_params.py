import math

import pytest

from camp_mujoco.robot.params import RobotConfigError, RobotParams
from camp_mujoco.robot.tracker import HeadingTracker, validate_decision, wrap_angle

LIMITS = ["max_speed", "max_accel", "max_jerk", "max_yaw_rate", "max_yaw_accel",
          "max_yaw_jerk", "max_wheel_speed", "mass", "wheel_radius", "track",
          "track_multiplier", "control_rate_hz", "decision_duration_s", "physics_timestep"]


def test_defaults_are_consistent():
    p = RobotParams()
    assert p.ticks_per_decision == 150 and p.decision_duration_s == 3.0
    assert p.substeps == 10
    assert p.control_dt == pytest.approx(0.02)
    assert p.effective_track == pytest.approx(0.555 * p.track_multiplier)
    assert p.mass == pytest.approx(46.034 + 4 * 2.637)


@pytest.mark.parametrize("field", LIMITS)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_non_finite_limit_names_field_and_value(field, value):
    with pytest.raises(RobotConfigError) as e:
        RobotParams(**{field: value})
    assert f"RobotParams.{field}" in str(e.value)
    assert repr(value) in str(e.value)


def test_non_integer_ticks_and_substeps_rejected():
    with pytest.raises(RobotConfigError, match="whole number of ticks"):
        RobotParams(decision_duration_s=1.01)
    with pytest.raises(RobotConfigError, match="physics_timestep"):
        RobotParams(physics_timestep=0.003)


def test_rest_margin_must_be_non_negative_and_shorter_than_a_decision():
    with pytest.raises(RobotConfigError, match="rest_margin_s"):
        RobotParams(rest_margin_s=-0.1)
    with pytest.raises(RobotConfigError, match="rest_margin_s"):
        RobotParams(rest_margin_s=3.0)
    assert RobotParams(rest_margin_s=0.0).rest_margin_s == 0.0


def test_wheel_speed_limit_must_reach_max_speed():
    with pytest.raises(RobotConfigError, match="max_wheel_speed"):
        RobotParams(max_wheel_speed=3.0)


def test_replace_validates_and_rejects_unknown():
    assert RobotParams().replace(max_speed=0.5).max_speed == 0.5
    with pytest.raises(RobotConfigError, match="unknown RobotParams field"):
        RobotParams().replace(max_sped=0.5)
    with pytest.raises(RobotConfigError, match="max_accel"):
        RobotParams().replace(max_accel=-2)


def test_params_frozen():
    with pytest.raises(Exception):
        RobotParams().max_speed = 3.0  # type: ignore[misc]


@pytest.mark.parametrize("step", [0.0, -0.5, math.nan, math.inf, "x", None])
def test_bad_step_length(step):
    with pytest.raises(RobotConfigError):
        validate_decision(0.0, step)


@pytest.mark.parametrize("heading", [math.nan, math.inf, None])
def test_bad_heading(heading):
    with pytest.raises(RobotConfigError):
        validate_decision(heading, 1.0)


def test_wrap_angle():
    for a, w in [(0.0, 0.0), (math.pi / 2, math.pi / 2), (3 * math.pi / 2, -math.pi / 2),
                 (-3 * math.pi / 2, math.pi / 2), (2 * math.pi + 0.1, 0.1)]:
        assert wrap_angle(a) == pytest.approx(w)


def _ideal_loop(p, headings, step=1.0):
    """The tracker on an ideal plant; returns logged references and commands."""
    tr = HeadingTracker(p)
    yaw = w = 0.0
    log = []
    for h in headings:
        tr.start_decision(h, step)
        dist = 0.0
        for k in range(p.ticks_per_decision):
            c = tr.tick(yaw, w, dist, p.decision_duration_s - k * p.control_dt)
            yaw += c.omega * p.control_dt
            w = c.omega
            dist += abs(c.v) * p.control_dt
            log.append((c.v_ref, c.omega_ref, c.a_ref, c.wheel_left, c.wheel_right, c.v))
    return log


def test_references_respect_all_limits():
    p = RobotParams()
    log = _ideal_loop(p, [0, 0, math.pi / 2, -math.pi, 0.3, 2.5, -2.5, 0, 0])
    dt = p.control_dt
    v = [r[0] for r in log]
    w = [r[1] for r in log]
    assert max(abs(x) for x in v) <= p.max_speed + 1e-9
    assert max(abs(x) for x in w) <= p.max_yaw_rate + 1e-9
    for seq, amax, jmax in ((v, p.max_accel, p.max_jerk), (w, p.max_yaw_accel, p.max_yaw_jerk)):
        acc = [(b - a) / dt for a, b in zip(seq, seq[1:])]
        jerk = [(b - a) / dt for a, b in zip(acc, acc[1:])]
        assert max(abs(x) for x in acc) <= amax * 1.001
        assert max(abs(x) for x in jerk) <= jmax * 1.001 + 1e-6
    # wheel commands clamped to the actuator range
    assert max(max(abs(r[3]), abs(r[4])) for r in log) <= p.max_wheel_speed + 1e-9


def _decision(p, e0, step=1.0, v0=0.0, lag=0.0):
    """One decision of the tracker on a unicycle with an optional first-order lag, from
    the (measured) start speed v0; returns per-tick (t, s, v_ref, omega_ref, v, omega, yaw)."""
    tr = HeadingTracker(p)
    tr.start_decision(e0, step, v0, 0.0)
    dt = p.control_dt
    k_lag = 1.0 if lag == 0 else 1.0 - math.exp(-dt / lag)
    yaw = w = s = 0.0
    v = v0
    log = []
    for k in range(p.ticks_per_decision):
        c = tr.tick(yaw, w, s, p.decision_duration_s - k * dt)
        v += k_lag * (c.v - v)
        w += k_lag * (c.omega - w)
        yaw += w * dt
        s += abs(v) * dt
        log.append(((k + 1) * dt, s, c.v_ref, c.omega_ref, v, w, yaw))
    return log


def _time_to_rest(log, v_tol=0.01, w_tol=0.02):
    moving = [t for t, _, _, _, v, w, _ in log if abs(v) > v_tol or abs(w) > w_tol]
    return moving[-1] + 0.02 if moving else 0.0


@pytest.mark.parametrize("deg", [0, 45])
def test_small_turn_covers_the_full_step_and_rests_in_time(deg):
    """Rest-to-rest: a 0 or 45 deg heading change with a 1 m step covers the step (within
    a few mm on the reference plant) and is at rest before the 3 s decision ends."""
    p = RobotParams()
    log = _decision(p, math.radians(deg), lag=0.1)
    t, s, vr, wr, v, w, yaw = log[-1]
    assert s == pytest.approx(1.0, abs=0.01)
    assert _time_to_rest(log) < p.decision_duration_s - 0.1
    assert abs(vr) < 1e-9 and abs(wr) < 1e-9 and abs(v) < 0.005 and abs(w) < 1e-3
    assert abs(math.degrees(math.radians(deg) - yaw)) < 0.5


@pytest.mark.parametrize("deg", [90, 135, 180, -180])
def test_large_turn_ends_at_rest_and_settled(deg):
    """Turning costs time: the step may be shorter, but the robot is at rest, omega = 0."""
    p = RobotParams()
    e0 = math.radians(deg) - (1e-9 if deg == 180 else 0.0)
    log = _decision(p, e0, lag=0.1)
    t, s, vr, wr, v, w, yaw = log[-1]
    assert 0.15 < s <= 1.0 + 5e-3
    assert abs(vr) < 1e-9 and abs(wr) < 1e-9 and abs(v) < 0.01 and abs(w) < 1e-3
    # 90 and 135 deg reach the heading; a reversal ends at rest ~12 deg short (README)
    assert abs(math.degrees(e0 - yaw)) < (1.5 if abs(deg) < 180 else 15.0)


@pytest.mark.parametrize("step", [0.2, 0.5, 1.0, 2.0, 5.0])
def test_forward_stop_fits_distance_and_time(step):
    """The forward target brakes within the remaining distance and the remaining time:
    never past the step by more than 5 mm, never negative speed, v_ref = 0 by the rest margin."""
    p = RobotParams()
    log = _decision(p, 0.0, step=step)
    s_end = log[-1][1]
    assert s_end <= step + 5e-3
    assert all(v >= -1e-12 for _, _, v, *_ in log)
    rest_from = p.decision_duration_s - p.rest_margin_s
    assert all(vr < 1e-9 for t, _, vr, *_ in log if t > rest_from + 1e-9)
    if step <= 1.0:
        assert s_end == pytest.approx(step, abs=0.01)
    else:  # long steps are limited by the 3 s decision
        assert s_end < step


def test_decision_starts_from_the_measured_speed():
    """Entering a 0.2 m step at 1 m/s (measured): the speed only falls, the robot stops
    within its jerk-limited braking distance and is at rest at the end."""
    p = RobotParams()
    log = _decision(p, 0.0, step=0.2, v0=1.0)
    vr = [r[2] for r in log]
    assert vr[0] < 1.0 and all(b <= a + 1e-12 for a, b in zip(vr, vr[1:]))
    brake = 1.0 ** 2 / (2 * p.max_accel) + 1.0 * p.max_accel / (2 * p.max_jerk)
    assert log[-1][1] < brake + 0.05 and abs(log[-1][2]) < 1e-9


def test_start_decision_rejects_non_finite_start_speed():
    tr = HeadingTracker(RobotParams())
    with pytest.raises(RobotConfigError, match="start velocity"):
        tr.start_decision(0.0, 1.0, math.nan, 0.0)
