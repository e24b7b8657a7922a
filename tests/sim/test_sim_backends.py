"""Both backends: limits on the logged trajectory, heading step response, collisions,
bad input, odometry, rendering, agreement."""

import math

import numpy as np
import pytest

from camp_mujoco.robot.params import RobotConfigError, RobotParams
from camp_mujoco.sim import make_backend
from camp_mujoco.world.layout import Box, Goal, Layout, Rect

BACKENDS = ["kinematic", "mujoco"]
P = RobotParams()


@pytest.fixture(scope="module")
def layout():
    return Layout(width=20, depth=15, resolution=0.1,
                  obstacles=(Box(10, 4, 11, 11, height=3, name="rack"),),
                  start_region=Rect(1, 1, 3, 3), goal=Goal(18, 13, 1.0), robot_radius=0.6)


@pytest.fixture(scope="module")
def hall():
    return Layout(width=40, depth=40, resolution=0.2, obstacles=(),
                  start_region=Rect(1, 1, 39, 39), goal=Goal(38, 38, 1.0), robot_radius=0.6)


def _run(backend, headings, step=1.0):
    rs = [backend.step_decision(h, step) for h in headings]
    cat = lambda f: np.concatenate([getattr(r, f) for r in rs])  # noqa: E731
    return rs, cat("times"), cat("speeds"), cat("yaws"), cat("v_ref")


@pytest.mark.parametrize("name", BACKENDS)
def test_straight_driving_reaches_speed_within_limits(name, hall):
    with make_backend(name, hall) as b:
        b.reset(5, 20, 0)
        rs, t, v, yaw, vref = _run(b, [0.0] * 5)
    dt = P.control_dt
    v = np.concatenate([[0.0], v])
    # rest-to-rest: every decision covers its 1 m and ends at rest
    n = P.ticks_per_decision
    assert np.all(np.abs(v[n::n]) < 0.01) and v.max() > 0.7
    # never exceeds max speed / acceleration / jerk on the logged (ground-truth) trajectory
    acc = np.diff(v) / dt
    jerk = np.diff(acc) / dt
    # MuJoCo: measured 0.9994 m/s, 0.999 m/s^2, 4.00 m/s^3 (the 20 ms servo command
    # filter removes the per-tick torque spikes); small margins for contact noise
    tol = 1e-9 if name == "kinematic" else 0.005
    assert v.max() <= P.max_speed * (1 + tol) + 1e-9
    assert np.abs(acc).max() <= P.max_accel * (1 + 4 * tol) + 1e-9
    assert np.abs(jerk).max() <= P.max_jerk * (1 + 10 * tol) + 1e-6
    # Ruckig reference is within the limits exactly
    vr = np.concatenate([[0.0], vref])
    assert vr.max() <= P.max_speed + 1e-9
    assert np.abs(np.diff(vr) / dt).max() <= P.max_accel + 1e-9
    assert np.abs(np.diff(np.diff(vr) / dt) / dt).max() <= P.max_jerk + 1e-6
    # straight
    assert np.abs(yaw).max() < 0.01
    assert all(r.distance_m == pytest.approx(1.0, abs=0.01) for r in rs)


@pytest.mark.parametrize("name", BACKENDS)
def test_heading_step_90_deg_settles(name, hall):
    """Documented: settles within +-2 deg in 1.6 s, overshoot < 3 deg (README), within
    the first (rest-to-rest) decision."""
    with make_backend(name, hall) as b:
        b.reset(20, 20, 0)
        rs, t, v, yaw, _ = _run(b, [math.pi / 2] * 2)
    err = np.degrees(math.pi / 2 - np.unwrap(yaw))
    settled = t >= 1.6
    assert np.abs(err[settled]).max() < 2.0
    assert -err.min() < 3.0  # overshoot
    assert np.abs(np.degrees(np.diff(yaw)) / P.control_dt).max() <= np.degrees(P.max_yaw_rate) * 1.1


@pytest.mark.parametrize("name", BACKENDS)
def test_driving_into_shelf_is_a_collision(name, layout):
    with make_backend(name, layout) as b:
        b.reset(8.0, 7.5, 0.0)  # shelf face at x = 10, 2 m ahead
        res = [b.step_decision(0.0, 1.0) for _ in range(5)]
        hit = [r.collided for r in res]
        assert any(hit), "never collided"
        first = hit.index(True)
        r = res[first]
        assert len(r.times) < P.ticks_per_decision
        assert r.duration_s < P.decision_duration_s
        # stopped at the shelf face: the front (0.495 m ahead) does not pass x = 10
        assert r.pose[0] < 10.0 - 0.45
        assert np.all(np.concatenate([x.positions[:, 0] for x in res]) < 10.0 - 0.45)
        assert r.pose[0] > 10.0 - 0.75
        # pushing on does not pass through either
        for _ in range(2):
            r2 = b.step_decision(0.0, 1.0)
            assert r2.collided and r2.pose[0] < 10.0 - 0.45


def test_kinematic_can_turn_away_after_collision(layout):
    """The disc model may turn in place at the obstacle (in MuJoCo the 0.99 m box would
    sweep its corners into the shelf; environments end the episode on a collision)."""
    with make_backend("kinematic", layout) as b:
        b.reset(8.0, 7.5, 0.0)
        while not b.step_decision(0.0, 1.0).collided:
            pass
        x_hit = b.pose[0]
        for _ in range(5):
            r = b.step_decision(math.pi, 1.0)
        assert not r.collided and b.pose[0] < x_hit - 1.0


def test_mujoco_collision_is_reported_from_contacts(layout):
    with make_backend("mujoco", layout) as b:
        b.reset(8.0, 7.5, 0.0)
        for _ in range(5):
            r = b.step_decision(0.0, 1.0)
            if r.collided:
                break
        assert r.collided
        pairs = b.obstacle_contacts()
        assert any(g == "shelf_0_rack" for _, g in pairs), pairs


@pytest.mark.parametrize("name", BACKENDS)
def test_bad_input(name, layout):
    with make_backend(name, layout) as b:
        with pytest.raises(RuntimeError, match="reset"):
            b.step_decision(0.0, 1.0)
        with pytest.raises(RobotConfigError, match="in collision"):
            b.reset(10.5, 7.0, 0.0)  # inside the shelf
        with pytest.raises(RobotConfigError, match="in collision"):
            b.reset(0.2, 7.0, 0.0)  # through the outer wall
        with pytest.raises(RobotConfigError, match="finite"):
            b.reset(math.nan, 7.0, 0.0)
        b.reset(3.0, 3.0, 0.0)
        for step in (0.0, -1.0, math.nan):
            with pytest.raises(RobotConfigError, match="step_length_m"):
                b.step_decision(0.0, step)
        with pytest.raises(RobotConfigError, match="heading_rad"):
            b.step_decision(math.inf, 1.0)


def test_make_backend_rejects_unknown(layout):
    with pytest.raises(ValueError, match="unknown backend"):
        make_backend("bullet", layout)
    with pytest.raises(TypeError):
        make_backend("kinematic", layout, lag_vv=0.1)
    with pytest.raises(RobotConfigError, match="max_accel"):
        make_backend("kinematic", layout, params=P.replace(max_accel=0.0))


def test_odometry_against_ground_truth(hall):
    """Encoders + gyro dead reckoning over 20 s of random compass decisions (README:
    0.14-0.26 m and < 0.02 rad over 4 seeds: the skid while braking in turns is invisible to
    the encoders); straight driving: < 1 cm."""
    rng = np.random.default_rng(3)
    with make_backend("mujoco", hall) as b:
        b.reset(20, 20, 0)
        for h in rng.integers(0, 8, 20) * math.pi / 4:
            r = b.step_decision(float(h), 1.0)
        x, y, yaw = r.pose
        ox, oy, oyaw = r.odometry_pose
    assert math.hypot(x - ox, y - oy) < 0.3
    assert abs((yaw - oyaw + math.pi) % (2 * math.pi) - math.pi) < 0.02
    with make_backend("mujoco", hall) as b:
        b.reset(10, 20, 0)
        for _ in range(10):
            r = b.step_decision(0.0, 1.0)
        assert math.dist(r.pose[:2], r.odometry_pose[:2]) < 0.01
        assert abs(r.pose[2] - r.odometry_pose[2]) < 1e-3


def test_results_are_consistent(layout):
    with make_backend("kinematic", layout) as b:
        b.reset(3, 3, 0)
        r1 = b.step_decision(math.pi / 4, 1.0)
        r2 = b.step_decision(math.pi / 4, 1.0)
    assert r1.positions.shape == (150, 2) and r1.times.shape == (150,)
    assert r1.times[0] == pytest.approx(0.02) and r2.times[-1] == pytest.approx(6.0)
    assert r1.duration_s == 3.0 and not r1.collided and r1.odometry_pose is None
    np.testing.assert_allclose(r2.positions[-1], r2.pose[:2])
    for f in ("yaws", "speeds", "yaw_rates", "v_ref", "omega_ref"):
        assert getattr(r2, f).shape == (150,) and np.isfinite(getattr(r2, f)).all()
    step = np.linalg.norm(np.diff(np.vstack([r1.positions[-1:], r2.positions]), axis=0), axis=1)
    # distance_m is the interpolated cumulative length of the tabulated path
    assert r2.distance_m == pytest.approx(step.sum(), rel=1e-4)


def test_agreement_kinematic_vs_mujoco():
    """Per-decision end-of-decision agreement on random sequences, both from the same pose
    at rest (README: mean ~0.035 m, ~1 deg)."""
    from camp_mujoco.sim.agreement import compare_backends

    a = compare_backends(n_sequences=2, decisions=6, seed=5).summary()
    assert a["per_decision_pos_mean_m"] < 0.08
    assert a["per_decision_pos_max_m"] < 0.25
    assert a["per_decision_yaw_mean_deg"] < 3.0


@pytest.mark.parametrize("name", BACKENDS)
def test_start_touching_a_shelf_face(name, layout):
    """A pose just outside the disc clearance, facing the shelf: collides at once, still
    returns at least one sample and never moves into the shelf."""
    with make_backend(name, layout) as b:
        x0 = 10.0 - layout.robot_radius - 0.005
        b.reset(x0, 7.5, 0.0)
        for _ in range(3):
            r = b.step_decision(0.0, 1.0)
            assert len(r.times) >= 1 and r.positions.shape == (len(r.times), 2)
            assert np.isfinite(r.pose).all() and r.pose[0] < 10.0 - 0.45
        assert r.collided
        assert np.all(np.abs(r.yaws) <= math.pi)


def test_mujoco_rejects_params_that_contradict_the_mjcf(layout):
    with pytest.raises(RobotConfigError, match="wheel_radius"):
        make_backend("mujoco", layout, params=P.replace(wheel_radius=0.2))


def test_mujoco_decisions_end_at_rest(hall):
    """Rest-to-rest in real physics: at the end of every decision |v| < 0.02 m/s and
    |omega| < 0.05 rad/s (README: measured residuals)."""
    rng = np.random.default_rng(11)
    with make_backend("mujoco", hall) as b:
        b.reset(20, 20, 0.3)
        for h in list(rng.integers(0, 8, 8) * math.pi / 4) + [math.pi, 0.0]:
            r = b.step_decision(float(h), 1.0)
            assert abs(r.speeds[-1]) < 0.02 and abs(r.yaw_rates[-1]) < 0.05


def test_table_agrees_with_exact_loop(hall):
    """The tabulated closed loop against the per-tick loop at random start yaw and heading:
    end pose < 1 mm / 0.05 deg at most e0; whole path within 1 mm median (README)."""
    rng = np.random.default_rng(2)
    with make_backend("kinematic", hall) as t, make_backend("kinematic", hall, exact=True) as e:
        end_pos, end_yaw, path = [], [], []
        for _ in range(40):
            yaw0, h = rng.uniform(-math.pi, math.pi, 2)
            t.reset(20, 20, yaw0)
            e.reset(20, 20, yaw0)
            a, b = t.step_decision(h, 1.0), e.step_decision(h, 1.0)
            assert a.positions.shape == b.positions.shape
            end_pos.append(math.dist(a.pose[:2], b.pose[:2]))
            end_yaw.append(abs((a.pose[2] - b.pose[2] + math.pi) % (2 * math.pi) - math.pi))
            path.append(np.abs(a.positions - b.positions).max())
            np.testing.assert_allclose(a.times, b.times)
    end_pos, end_yaw = np.array(end_pos), np.degrees(end_yaw)
    assert np.median(end_pos) < 1e-3 and np.median(end_yaw) < 0.05
    # measured 75 % of random e0 within both; the closed loop has steep transitions
    # (wheel-clamp / Ruckig profile switches) that 0.5 deg bins do not resolve
    assert np.mean((end_pos < 1e-3) & (end_yaw < 0.05)) > 0.6
    assert end_pos.max() < 0.02 and end_yaw.max() < 1.0 and np.median(path) < 1e-3


def test_kinematic_results_do_not_depend_on_history(hall):
    """Table entries are pure functions of their key: the same decision from the same pose
    gives the same result after any history, in any backend of the process."""
    with make_backend("kinematic", hall) as a:
        a.reset(20, 20, 0.1)
        r1 = a.step_decision(1.0, 1.0)
        for h in (2.0, -1.0, 3.0):
            a.step_decision(h, 1.0)
        with make_backend("kinematic", hall) as b:
            b.reset(20, 20, 0.1)
            r2 = b.step_decision(1.0, 1.0)
    np.testing.assert_array_equal(r1.positions, r2.positions)
    np.testing.assert_array_equal(r1.yaws, r2.yaws)
