"""The planar lidar: ranges against distances worked out by hand, on both backends."""

import math

import numpy as np
import pytest

from camp_mujoco.sim import make_backend
from camp_mujoco.sim.lidar import KinematicLidar, MujocoLidar, make_lidar
from camp_mujoco.world import Box, Goal, Layout, Rect
from camp_mujoco.world.lidar import LidarParams, add_noise, beam_angles, cast_rays

S2 = math.sqrt(2.0)


@pytest.fixture(scope="module")
def layout():
    """A 10 x 8 m hall, a 2 m tall rack [4, 6] x [3, 5] and a 0.3 m low box [1.5, 2.5] x
    [6, 7] (below the 0.425 m lidar: not seen)."""
    rack = Box(4.0, 3.0, 6.0, 5.0, height=2.0, name="rack")
    low = Box(1.5, 6.0, 2.5, 7.0, height=0.3, name="low")
    return Layout(width=10.0, depth=8.0, resolution=0.2, obstacles=(rack, low),
                  start_region=Rect(1.0, 1.0, 3.0, 5.0), goal=Goal(9.0, 7.0, 0.5),
                  robot_radius=0.6)


#: From (2, 4), yaw 0, 8 beams 45 deg apart: E hits the rack at x = 4; NE passes over the
#: rack's top edge and meets the north wall at (6, 8); N passes over the low box to the
#: north wall; NW / SW meet the west wall at y = 6 / 2; W the west wall; S the south wall;
#: SE passes under the rack and meets the south wall at (6, 0).
HAND_8 = [2.0, 4 * S2, 4.0, 2 * S2, 2.0, 2 * S2, 4.0, 4 * S2]


def test_beam_angles_full_circle_and_fan():
    np.testing.assert_allclose(beam_angles(LidarParams(beams=4)), [0, math.pi / 2, math.pi,
                                                                   1.5 * math.pi])
    np.testing.assert_allclose(beam_angles(LidarParams(beams=3, fov=math.pi)),
                               [-math.pi / 2, 0, math.pi / 2])
    np.testing.assert_allclose(beam_angles(LidarParams(beams=1, fov=1.0)), [0.0])


def test_cast_rays_equals_hand_distances(layout):
    p = LidarParams(beams=8, range_max=10.0)
    np.testing.assert_allclose(cast_rays(layout, [2.0, 4.0, 0.0], p), HAND_8, atol=1e-12)
    # 22.5 deg: hits the rack's west face at y = 4 + 2 tan(22.5 deg) < 5
    one = cast_rays(layout, [2.0, 4.0, 0.0], p, angles=np.array([math.radians(22.5)]))
    assert one[0] == pytest.approx(2.0 / math.cos(math.radians(22.5)), abs=1e-12)
    # rotated by the yaw: beam 0 now points north
    turned = cast_rays(layout, [2.0, 4.0, math.pi / 2], p)
    np.testing.assert_allclose(turned, np.roll(HAND_8, -2), atol=1e-12)
    # the range cap, and several poses at once
    capped = cast_rays(layout, [[2.0, 4.0, 0.0], [8.0, 4.0, math.pi]], LidarParams(beams=8,
                                                                                   range_max=3.0))
    np.testing.assert_allclose(capped[0], np.minimum(HAND_8, 3.0), atol=1e-12)
    assert capped[1, 0] == pytest.approx(2.0)  # west from x = 8 to the rack's east face x = 6
    # inside a box or outside the hall: 0
    assert not cast_rays(layout, [5.0, 4.0, 0.0], p).any()
    assert not cast_rays(layout, [-1.0, 4.0, 0.0], p).any()
    # a lidar mounted above the rack sees over it
    np.testing.assert_allclose(cast_rays(layout, [2.0, 4.0, 0.0], LidarParams(beams=1,
                                                                              height=2.5)), [8.0])


@pytest.mark.parametrize("backend_name", ["kinematic", "mujoco"])
def test_backend_lidar_equals_hand_distances(layout, backend_name):
    p = LidarParams(beams=8, range_max=10.0)
    with make_backend(backend_name, layout) as backend:
        lidar = make_lidar(backend, p)
        assert isinstance(lidar, KinematicLidar if backend_name == "kinematic" else MujocoLidar)
        backend.reset(2.0, 4.0, 0.0)
        np.testing.assert_allclose(lidar.scan(), HAND_8, atol=1e-6)
        backend.reset(2.0, 4.0, math.pi / 2)
        np.testing.assert_allclose(lidar.scan(), np.roll(HAND_8, -2), atol=1e-6)
        backend.reset(2.0, 4.0, 0.0)
        capped = make_lidar(backend, LidarParams(beams=8, range_max=3.0)).scan()
        np.testing.assert_allclose(capped, np.minimum(HAND_8, 3.0), atol=1e-6)


def test_mujoco_lidar_site_and_rays_see_obstacles_only(layout):
    with make_backend("mujoco", layout) as backend:
        m = backend.model
        site = m.site("lidar")
        assert site.bodyid[0] == m.body("chassis").id
        backend.reset(2.0, 4.0, 0.0)
        lidar = make_lidar(backend, LidarParams(beams=64))
        lidar.scan()
        obstacles = m.body("obstacles").id
        hit = lidar._geomid[lidar._geomid >= 0]
        assert hit.size and (m.geom_bodyid[hit] == obstacles).all()


@pytest.mark.slow
def test_mujoco_lidar_follows_the_robot_after_decisions(layout):
    """After real decisions the MuJoCo scan from the lidar site matches the exact cast at
    the MuJoCo ground-truth pose (the chassis rests nearly level)."""
    p = LidarParams(beams=32)
    with make_backend("mujoco", layout) as backend:
        lidar = make_lidar(backend, p)
        backend.reset(2.0, 2.0, 0.0)
        for heading in (0.0, math.pi / 2, math.pi / 4, math.pi):
            backend.step_decision(heading, 1.0)
            np.testing.assert_allclose(lidar.scan(), cast_rays(layout, backend.pose, p),
                                       atol=1e-3)


def test_noise_is_reproducible_and_clipped():
    p = LidarParams(beams=16, range_max=5.0, noise_std=0.5)
    ranges = np.linspace(0.0, 5.0, 16)
    a = add_noise(ranges, p, np.random.default_rng(3))
    b = add_noise(ranges, p, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, ranges)
    assert a.min() >= 0.0 and a.max() <= 5.0
    exact = add_noise(ranges, LidarParams(beams=16, range_max=5.0), np.random.default_rng(3))
    np.testing.assert_array_equal(exact, ranges)


@pytest.mark.parametrize("kwargs, message", [
    ({"beams": -1}, "beams must be an integer >= 1, got -1"),
    ({"beams": 0}, "beams must be an integer >= 1, got 0"),
    ({"beams": 2.5}, "beams must be an integer >= 1, got 2.5"),
    ({"beams": True}, "beams must be an integer >= 1, got True"),
    ({"noise_std": float("nan")}, "noise_std must be a finite number >= 0, got nan"),
    ({"noise_std": -0.1}, "noise_std must be a finite number >= 0, got -0.1"),
    ({"range_max": 0.0}, "range_max must be a finite number > 0, got 0.0"),
    ({"range_max": -3}, "range_max must be a finite number > 0, got -3"),
    ({"range_max": float("inf")}, "range_max must be a finite number > 0, got inf"),
    ({"range_max": "far"}, "range_max must be a number, got 'far'"),
    ({"fov": 7.0}, "fov must be in (0, 2 pi] rad, got 7.0"),
    ({"fov": 0.0}, "fov must be a finite number > 0, got 0.0"),
])
def test_bad_lidar_parameters_name_argument_and_value(kwargs, message):
    with pytest.raises(ValueError) as err:
        LidarParams(**kwargs)
    assert message in str(err.value)


def test_lidar_from_dict_rejects_unknown_keys():
    assert LidarParams.from_value({"beams": 8}).beams == 8
    with pytest.raises(ValueError, match=r"unknown lidar keys \['beam'\]"):
        LidarParams.from_value({"beam": 8})
