"""Local sensing in CampNav: the scan observation, action masks, the safety filter."""

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import camp_mujoco  # noqa: F401
from camp_mujoco.envs.action_mask import ActionMasker, distance_to_segments, seen_segments
from camp_mujoco.envs.camp_nav import HEADINGS_RAD
from camp_mujoco.envs.safety import SafetyFilter, nearest_allowed
from camp_mujoco.robot.params import RobotParams
from camp_mujoco.scenario import list_scenarios
from camp_mujoco.sim import make_backend
from camp_mujoco.sim.lidar import make_lidar
from camp_mujoco.world import Box, Goal, Layout, Rect
from camp_mujoco.world.lidar import LidarParams, cast_rays

KINEMATIC = "camp_mujoco/CampNav-v0"
MUJOCO = "camp_mujoco/CampNavMujoco-v0"
#: thesis: rack [5, 17] x [14, 15.2]; this pose faces it from 1.1 m (north is blocked)
FACING_RACK = (10.0, 12.9, math.pi / 2)


def test_scan_in_observation_and_documented_bounds():
    env = gym.make(KINEMATIC, observe_scan=True, lidar={"beams": 16, "range_max": 8.0})
    obs, info = env.reset(seed=0)
    assert obs.shape == (2 + 16,) and env.observation_space.contains(obs)
    u = env.unwrapped
    np.testing.assert_allclose(obs[2:], cast_rays(u.layout, u.backend.pose, u.lidar), atol=1e-5)
    assert env.observation_space.high[2:].tolist() == [8.0] * 16
    assert "observe_scan" in type(u).__doc__ and "lidar ranges" in type(u).__doc__


@pytest.mark.parametrize("env_id", [KINEMATIC, MUJOCO])
def test_check_env_with_scan_and_rendering(env_id):
    env = gym.make(env_id, render_mode="rgb_array", observe_scan=True, action_mask=True,
                   lidar={"noise_std": 0.02})
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


@pytest.mark.parametrize("env_id", [KINEMATIC, MUJOCO])
def test_sb3_check_env_with_scan(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, render_mode="rgb_array", observe_scan=True, action_mask=True)
    sb3_checker.check_env(env.unwrapped, warn=True, skip_render_check=False)
    env.close()


def test_noisy_scan_is_reproducible_from_the_seed():
    def run(seed):
        env = gym.make(KINEMATIC, observe_scan=True, action_mask=True,
                       lidar={"noise_std": 0.05})
        out = [env.reset(seed=seed)[0]]
        for a in (0, 2, 2, 4):
            out.append(env.step(a)[0])
        return np.array(out)

    a, b = run(5), run(5)
    np.testing.assert_array_equal(a, b)
    env = gym.make(KINEMATIC, observe_scan=True)
    exact = env.reset(seed=5)[0]
    assert not np.array_equal(a[0][2:], exact[2:])  # noise was added (same start)
    np.testing.assert_array_equal(a[0][:2], exact[:2])


def test_pickle_round_trip_keeps_scan_and_mask():
    env = gym.make(KINEMATIC, observe_scan=True, action_mask=True,
                   lidar={"noise_std": 0.05}).unwrapped
    env.reset(seed=1)
    for a in (2, 2, 1):
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(3)
    b = clone.step(3)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[4]["action_mask"], b[4]["action_mask"])


def test_mask_in_info_and_action_masks_is_information_only():
    env = gym.make(KINEMATIC, action_mask=True)
    u = env.unwrapped
    obs, info = env.reset(options={"start": FACING_RACK})
    mask = info["action_mask"]
    assert mask.dtype == np.int8 and mask.shape == (8,)
    np.testing.assert_array_equal(u.action_masks(), mask.astype(bool))
    assert u.action_masks().dtype == bool
    assert mask[2] == 0 and mask[6] == 1  # north into the rack is blocked, south is free
    # the dynamics are unchanged: the blocked heading still collides
    _, reward, terminated, _, info = env.step(2)
    assert terminated and info["collided"] and reward < -99
    # without the option, no mask in info, but action_masks() still works
    plain = gym.make(KINEMATIC)
    _, info = plain.reset(options={"start": FACING_RACK})
    assert "action_mask" not in info
    np.testing.assert_array_equal(plain.unwrapped.action_masks(), mask.astype(bool))


def test_action_masks_before_reset_is_an_error():
    with pytest.raises(RuntimeError, match="reset"):
        gym.make(KINEMATIC).unwrapped.action_masks()


@pytest.mark.parametrize("kwargs, message", [
    ({"lidar": {"beams": -4}}, "lidar beams must be an integer >= 1, got -4"),
    ({"lidar": {"noise_std": float("nan")}}, "lidar noise_std must be a finite number >= 0, got nan"),
    ({"lidar": {"range_max": 0}}, "lidar range_max must be a finite number > 0, got 0"),
    ({"lidar": {"rays": 3}}, "unknown lidar keys ['rays']"),
    ({"mask_margin": -0.1}, "mask_margin must be a finite number >= 0 [m], got -0.1"),
    ({"mask_margin": float("nan")}, "mask_margin must be a finite number >= 0 [m], got nan"),
    ({"empty_mask": "all"}, "empty_mask must be one of ('zeros', 'least_bad'), got 'all'"),
])
def test_bad_sensing_arguments(kwargs, message):
    with pytest.raises(ValueError) as err:
        gym.make(KINEMATIC, **kwargs)
    assert message in str(err.value)


# ------------------------------------------------------------------------ the masker
@pytest.fixture(scope="module")
def corridor():
    """A 12 x 6 m hall with a rack [6, 8] x [0, 3]: south-east of the start is blocked."""
    rack = Box(6.0, 0.0, 8.0, 3.0, height=2.0)
    return Layout(width=12.0, depth=6.0, resolution=0.2, obstacles=(rack,),
                  start_region=Rect(1.0, 1.0, 4.0, 5.0), goal=Goal(11.0, 5.0, 0.5),
                  robot_radius=0.6)


def test_distance_to_segments_by_hand():
    a = np.array([[0.0, 0.0], [5.0, 5.0]])
    b = np.array([[2.0, 0.0], [5.0, 5.0]])  # a segment on the x axis and a point
    d = distance_to_segments(np.array([[1.0, 1.0], [3.0, 0.0], [5.0, 6.0]]), a, b)
    np.testing.assert_allclose(d, [1.0, 1.0, 1.0])
    assert distance_to_segments(np.zeros((2, 2)), a[:0], b[:0]).tolist() == [np.inf, np.inf]


def test_seen_segments_join_close_hits_only():
    angles = np.array([0.0, 0.1, 0.2, math.pi])
    ranges = np.array([2.0, 2.0, 10.0, 3.0])  # beam 2 sees nothing
    a, b = seen_segments((0.0, 0.0), 0.0, ranges, angles, 10.0, 1.0, closed=True)
    # three hit points and one link (beams 0-1, 0.2 m apart); beams 3-0 are 5 m apart
    assert len(a) == 4
    assert np.allclose(a[3], [2.0, 0.0]) and np.allclose(b[3], [2 * math.cos(0.1),
                                                               2 * math.sin(0.1)])


def test_masker_blocks_headings_into_the_rack_by_hand(corridor):
    """From (6.4, 4.2) facing east the rack's top face (y = 3) is 1.2 m south: S, SE and SW
    reach it within one decision, the other headings do not."""
    lidar = LidarParams()
    masker = ActionMasker(RobotParams(), 1.0, lidar, HEADINGS_RAD, corridor.robot_radius,
                          grid_resolution=corridor.resolution)
    pose = (6.4, 4.2, 0.0)
    mask = masker.mask(pose, cast_rays(corridor, pose, lidar))
    assert mask.tolist() == [1, 1, 1, 1, 1, 0, 0, 0]
    # the same pose with nothing seen: everything allowed
    assert masker.mask(pose, np.full(32, lidar.range_max)).all()
    with pytest.raises(ValueError, match=r"ranges must have shape \(32,\)"):
        masker.mask(pose, np.ones(8))


@pytest.mark.parametrize("kwargs, message", [
    ({"robot_radius": 0.0}, "robot_radius must be a finite number > 0 [m], got 0.0"),
    ({"step_length": -1.0}, "step_length must be a finite number > 0 [m], got -1.0"),
    ({"margin": float("nan")}, "margin must be a finite number >= 0 [m], got nan"),
    ({"grid_resolution": 0.0}, "grid_resolution must be a finite number > 0 [m] or None"),
])
def test_masker_bad_arguments(kwargs, message):
    args = dict(robot_params=RobotParams(), step_length=1.0, lidar=LidarParams(),
                headings=HEADINGS_RAD, robot_radius=0.6)
    args.update(kwargs)
    with pytest.raises(ValueError) as err:
        ActionMasker(**args)
    assert message in str(err.value)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["thesis", "dense_aisles"])
def test_kinematic_and_mujoco_masks_agree_on_the_same_poses(scenario):
    """Poses from a masked MuJoCo rollout: the kinematic lidar at the MuJoCo pose gives the
    same ranges (to 1e-5 m) and the same mask as the MuJoCo lidar from its site."""
    env = gym.make(MUJOCO, scenario=scenario, action_mask=True)
    u = env.unwrapped
    kin = make_backend("kinematic", u.layout)
    kin.reset(*u.layout.start_region.center, 0.0)
    kin_lidar = make_lidar(kin, u.lidar)
    rng = np.random.default_rng(1)
    _, info = env.reset(seed=3)
    agree = 0
    for _ in range(40):
        kin.set_pose(u.backend.pose)
        ranges_kin = kin_lidar.scan()
        ranges_mj = u.sensing.scan(u.np_random)
        np.testing.assert_allclose(ranges_kin, ranges_mj, atol=1e-5)
        mask_kin = u.sensing.masker.mask(u.backend.pose, ranges_kin)
        agree += int(np.array_equal(mask_kin, info["action_mask"]))
        action = int(rng.choice(np.flatnonzero(info["action_mask"])))
        _, _, terminated, truncated, info = env.step(action)
        assert not info["collided"]  # the mask kept MuJoCo's Husky clear as well
        if terminated or truncated:
            _, info = env.reset()
    assert agree == 40
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("scenario", list_scenarios())
def test_masked_random_policy_never_collides(scenario):
    """10^4 decisions of a uniformly random policy over the allowed headings (episodes
    restart at random starts): no collision, and the mask is never empty."""
    env = gym.make(KINEMATIC, scenario=scenario, action_mask=True)
    rng = np.random.default_rng(0)
    _, info = env.reset(seed=0)
    collisions = empty = 0
    for _ in range(10_000):
        allowed = np.flatnonzero(info["action_mask"])
        empty += allowed.size == 0
        action = int(rng.choice(allowed)) if allowed.size else int(rng.integers(8))
        _, _, terminated, truncated, info = env.step(action)
        collisions += info["collided"]
        if terminated or truncated:
            _, info = env.reset()
    assert collisions == 0 and empty == 0


#: A pose of `dense_aisles` (x, y, yaw) [m, m, rad] next to a rack end at which the lidar
#: mask blocks every heading (found by `benchmarks/empty_mask.py`); heading 2 (north) has
#: the largest clearance, and the kinematic robot stepping it does not collide.
BLOCKED_EVERYWHERE = (6.3129462488106025, 14.91206756337264, -1.5383179257130841)


def test_empty_mask_modes_at_a_pose_where_every_heading_is_blocked():
    zeros = gym.make(KINEMATIC, scenario="dense_aisles", action_mask=True)
    _, info = zeros.reset(options={"start": BLOCKED_EVERYWHERE})
    assert not info["action_mask"].any() and not zeros.unwrapped.action_masks().any()
    least_bad = gym.make(KINEMATIC, scenario="dense_aisles", action_mask=True,
                         empty_mask="least_bad")
    _, info = least_bad.reset(options={"start": BLOCKED_EVERYWHERE})
    sensing = least_bad.unwrapped.sensing
    clearance = sensing.masker.clearances(least_bad.unwrapped.pose, sensing.scan(None))
    assert (clearance < 0).all()
    assert info["action_mask"].tolist() == (clearance == clearance.max()).astype(int).tolist()
    assert info["action_mask"].tolist() == [0, 0, 1, 0, 0, 0, 0, 0]
    # the safety filter over the least-bad mask takes that heading, and it does not collide
    filtered = SafetyFilter(least_bad)
    filtered.reset(options={"start": BLOCKED_EVERYWHERE})
    _, _, terminated, _, info = filtered.step(6)  # south, into the rack
    assert info["safety_action"] == 2 and not info["collided"] and not terminated
    # over the all-zero mask the filter keeps the heading asked for
    _, _, _, _, info = SafetyFilter(zeros).step(6)
    assert info["safety_action"] == 6 and not info["safety_filtered"]


def test_least_bad_mask_equals_the_plain_mask_where_some_heading_is_clear(corridor):
    lidar = LidarParams()
    masker = ActionMasker(RobotParams(), 1.0, lidar, HEADINGS_RAD, corridor.robot_radius,
                          grid_resolution=corridor.resolution)
    for pose in [(6.4, 4.2, 0.0), (2.0, 2.0, 1.0), (9.0, 4.0, -2.0)]:
        ranges = cast_rays(corridor, pose, lidar)
        plain = masker.mask(pose, ranges)
        assert plain.any()
        assert masker.mask(pose, ranges, least_bad=True).tolist() == plain.tolist()


# -------------------------------------------------------------------- safety filter
def test_nearest_allowed_by_hand():
    assert nearest_allowed(2, np.array([0, 0, 1, 0, 0, 0, 0, 0])) == 2
    assert nearest_allowed(2, np.array([0, 0, 0, 0, 1, 0, 1, 0])) == 4  # tie: CCW first
    assert nearest_allowed(2, np.array([1, 0, 0, 0, 0, 0, 0, 0])) == 0
    assert nearest_allowed(0, np.array([0, 0, 0, 0, 0, 0, 0, 1])) == 7
    assert nearest_allowed(5, np.zeros(8, np.int8)) == 5  # nothing allowed: unchanged


@pytest.mark.parametrize("env_id", [KINEMATIC, MUJOCO])
def test_safety_filter_replaces_a_blocked_heading(env_id):
    env = SafetyFilter(gym.make(env_id, action_mask=True))
    _, info = env.reset(options={"start": FACING_RACK})
    mask = info["action_mask"]
    assert mask[2] == 0
    _, _, terminated, _, info = env.step(2)
    assert info["safety_filtered"] and info["safety_requested"] == 2
    assert mask[info["safety_action"]] == 1
    assert info["safety_action"] == nearest_allowed(2, mask)
    assert not info["collided"] and not terminated
    # an allowed heading passes unchanged
    allowed = int(np.flatnonzero(info["action_mask"])[0])
    _, _, _, _, info = env.step(allowed)
    assert not info["safety_filtered"] and info["safety_action"] == allowed
    with pytest.raises(ValueError, match="action must be an int"):
        env.step(9)
    env.close()


# ------------------------------------------------- the task-model env (after the refactor)
def test_scan_after_each_step_is_taken_at_the_decision_end_pose():
    """The kinematic env moves the robot with the task model and places its backend at the
    end pose (`KinematicBackend.place`): every scan is the exact cast from that pose."""
    env = gym.make(KINEMATIC, observe_scan=True, observe_heading=True, action_mask=True)
    u = env.unwrapped
    obs, info = env.reset(seed=2)
    for a in (0, 2, 2, 5, 7, 1, 3):
        obs, _, terminated, _, info = env.step(a)
        pose = info["pose"]
        assert u.backend.pose == pose == (u.task_state.x.item(0), u.task_state.y.item(0),
                                          u.task_state.yaw.item(0))
        np.testing.assert_allclose(obs[3:], cast_rays(u.layout, pose, u.lidar), atol=1e-5)
        mask = u.sensing.masker.mask(pose, cast_rays(u.layout, pose, u.lidar))
        np.testing.assert_array_equal(info["action_mask"], mask)
        if terminated:
            obs, info = env.reset()


def test_scan_observation_structure_is_last():
    env = gym.make(KINEMATIC, observe_scan=True, observe_radio=True, lidar={"beams": 4})
    structure = env.unwrapped.observation_structure
    assert list(structure) == ["x", "y", "serving_rsrp_dbm", "serving_cell", "scan_0",
                               "scan_1", "scan_2", "scan_3"]
    assert list(structure.values()) == list(range(8))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (8,) and env.observation_space.contains(obs)


def test_default_observation_is_unchanged_by_the_sensing_options():
    """A lidar or a mask in info does not change the observation or any later draw."""
    plain = gym.make(KINEMATIC, observe_heading=True)
    masked = gym.make(KINEMATIC, observe_heading=True, action_mask=True,
                      lidar={"beams": 16})
    a, b = plain.reset(seed=4)[0], masked.reset(seed=4)[0]
    np.testing.assert_array_equal(a, b)
    for action in (1, 1, 2, 0):
        ra, rb = plain.step(action), masked.step(action)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1] and ra[2] == rb[2]
    assert masked.observation_space == plain.observation_space


@pytest.mark.parametrize("kwargs", [{"observe_scan": True}, {"action_mask": True},
                                    {"lidar": {"beams": 8}}, {"mask_margin": 0.1},
                                    {"empty_mask": "least_bad"}])
def test_vector_env_refuses_sensing_with_a_clear_error(kwargs):
    with pytest.raises(ValueError, match="no local sensing.*vectorization_mode='sync'"):
        gym.make_vec(KINEMATIC, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)


def test_sync_vector_env_of_single_envs_has_sensing():
    envs = gym.make_vec(KINEMATIC, num_envs=2, vectorization_mode="sync", observe_scan=True,
                        action_mask=True, lidar={"beams": 8})
    obs, info = envs.reset(seed=0)
    assert obs.shape == (2, 2 + 8) and info["action_mask"].shape == (2, 8)
    envs.close()


def test_mujoco_env_rebinds_the_lidar_after_close():
    """close() drops the MuJoCo backend; render and reset rebuild it and the lidar follows."""
    env = gym.make(MUJOCO, render_mode="rgb_array", observe_scan=True, action_mask=True)
    u = env.unwrapped
    obs, info = env.reset(options={"start": FACING_RACK})
    obs, _, _, _, info = env.step(6)
    mask = u.action_masks()
    env.close()
    assert u.backend is None
    env.render()  # the backend is rebuilt and replayed to the same pose
    assert u.sensing.backend is u.backend
    np.testing.assert_array_equal(u.action_masks(), mask)
    obs2, _, _, _, info2 = env.step(6)
    np.testing.assert_allclose(obs2[2:], make_lidar(u.backend, u.lidar).scan(), atol=1e-9)
    env.close()
    obs3, info3 = env.reset(options={"start": FACING_RACK})
    assert u.sensing.backend is u.backend
    np.testing.assert_allclose(obs3[2:], cast_rays(u.layout, u.backend.pose, u.lidar),
                               atol=1e-5)
    assert info3["action_mask"][2] == 0
    env.close()
