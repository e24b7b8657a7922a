import math

import pytest

from camp_mujoco.robot.params import RobotConfigError, RobotParams
from camp_mujoco.robot.tracker import HeadingTracker, validate_decision, wrap_angle

LIMITS = ["max_speed", "max_accel", "max_jerk", "max_yaw_rate", "max_yaw_accel",
          "max_yaw_jerk", "max_wheel_speed", "mass", "wheel_radius", "track",
          "track_multiplier", "control_rate_hz", "decision_duration_s", "physics_timestep"]


def test_defaults_are_consistent():
    p = RobotParams()
    assert p.ticks_per_decision == 50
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


def _drive(tr, p, heading, step, v0_dist=None):
    dist, vs = 0.0, []
    for k in range(p.ticks_per_decision):
        c = tr.tick(0.0, 0.0, dist, p.decision_duration_s - k * p.control_dt)
        dist += c.v * p.control_dt
        vs.append((dist, c.v))
    return dist, vs


def test_short_steps_are_paced_to_the_step_length():
    """Steady state: each 1 s decision covers its step length (here 0.3 m)."""
    p = RobotParams()
    tr = HeadingTracker(p)
    dists = []
    for _ in range(5):
        tr.start_decision(0.0, 0.3)
        dists.append(_drive(tr, p, 0.0, 0.3)[0])
    assert dists[0] < 0.3 + 1e-9
    for d in dists[1:]:
        assert d == pytest.approx(0.3, abs=0.03)


def test_tracker_stops_after_step_length():
    """Entering a short step at full speed: once the step is driven, speed only falls."""
    p = RobotParams()
    tr = HeadingTracker(p)
    for _ in range(3):
        tr.start_decision(0.0, 1.0)
        _drive(tr, p, 0.0, 1.0)
    assert tr.reference[0] == pytest.approx(1.0, abs=0.01)
    tr.start_decision(0.0, 0.2)
    dist, vs = _drive(tr, p, 0.0, 0.2)
    after = [v for d, v in vs if d >= 0.2]
    assert after, "the step length should be reached in this decision"
    assert all(b <= a + 1e-12 for a, b in zip(after, after[1:]))
    assert after[-1] < 0.3
