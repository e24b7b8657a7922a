"""The registered CAMP environments: API conformance, determinism, reward, episode end."""

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import camp_mujoco
from camp_mujoco.envs.camp_nav import HEADINGS_RAD
from camp_mujoco.envs.reward import RewardParams, RewardWeights, combine, reward_terms

KINEMATIC = "camp_mujoco/CampNav-v0"
MUJOCO = "camp_mujoco/CampNavMujoco-v0"
ALL_IDS = sorted(camp_mujoco.ENV_IDS)


def rollout(env, seed: int, n: int, actions_seed: int = 0):
    rng = np.random.default_rng(actions_seed)
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    rewards = []
    for _ in range(n):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(8)))
        trace.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            obs, _ = env.reset()
            trace.append(obs)
    return np.array(trace), np.array(rewards)


def test_both_ids_registered():
    assert ALL_IDS == [KINEMATIC, MUJOCO]
    for env_id in ALL_IDS:
        assert gym.spec(env_id).max_episode_steps == 1000


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_check_env_passes_with_rendering(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    frame = env.unwrapped.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_same_seed_same_rollout(env_id):
    n = 40 if env_id == KINEMATIC else 12
    a = rollout(gym.make(env_id), seed=7, n=n)
    b = rollout(gym.make(env_id), seed=7, n=n)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    c = rollout(gym.make(env_id), seed=8, n=n)
    assert not np.array_equal(a[0][0], c[0][0])


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_pickle_round_trip_continues_identically(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=3)
    for action in (0, 1, 2):
        env.step(action)
    clone = pickle.loads(pickle.dumps(env))
    for action in (2, 3, 4):
        a = env.step(action)
        b = clone.step(action)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]
    np.testing.assert_array_equal(env.reset()[0], clone.reset()[0])  # same generator state


def test_sync_vector_env():
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(KINEMATIC) for _ in range(2)])
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2, 2)
    obs, rewards, terminated, truncated, infos = envs.step(np.array([0, 4]))
    assert rewards.shape == (2,) and obs.shape == (2, 2)
    envs.close()


def test_record_video_writes_a_file(tmp_path):
    from gymnasium.wrappers import RecordVideo

    folder = tmp_path / "videos"  # not yet there: RecordVideo warns about an existing one
    env = RecordVideo(gym.make(KINEMATIC, render_mode="rgb_array"), str(folder),
                      episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(5):
        env.step(0)
    env.close()
    files = list(folder.glob("*.mp4"))
    assert files and files[0].stat().st_size > 1000
    import cv2

    video = cv2.VideoCapture(str(files[0]))
    assert video.get(cv2.CAP_PROP_FPS) == pytest.approx(4.0, abs=0.01)  # the time-lapse
    video.release()


def test_reward_equals_weighted_sum_of_terms():
    weights = RewardWeights(0.7, 2.0, 0.5)
    env = gym.make(KINEMATIC, reward_weights=weights).unwrapped
    env.reset(seed=11)
    rng = np.random.default_rng(1)
    seen_handover = False
    for _ in range(300):
        _, reward, terminated, _, info = env.step(int(rng.integers(8)))
        expected = (0.7 * info["reward_delay"] + 2.0 * info["reward_signal"]
                    + 0.5 * info["reward_handover"])
        assert reward == pytest.approx(expected, abs=1e-12)
        assert info["reward_handover"] == -10.0 * info["handovers"]
        assert -0.1 <= info["reward_signal"] <= 0.0
        seen_handover |= info["handovers"] > 0
        if terminated:
            env.reset()


def test_reward_terms_by_hand():
    p = RewardParams()
    t = reward_terms(distance_before=10.0, distance_after=9.2, step_length=1.0,
                     reached_goal=False, collided=False, mean_rsrp_dbm=-90.0, handovers=1,
                     params=p)
    assert t["delay"] == pytest.approx(0.8 - 0.05)
    assert t["signal"] == pytest.approx(0.1 * (0.5 ** 2 - 1))  # -90 is mid-band
    assert t["handover"] == -10.0
    assert combine(t, RewardWeights(1, 1, 1)) == pytest.approx(0.75 - 0.075 - 10)
    assert reward_terms(distance_before=1, distance_after=0.5, step_length=1,
                        reached_goal=True, collided=False, mean_rsrp_dbm=-50,
                        handovers=0)["delay"] == 100.0
    assert reward_terms(distance_before=1, distance_after=0.5, step_length=1,
                        reached_goal=True, collided=True, mean_rsrp_dbm=-50,
                        handovers=0)["delay"] == -100.0


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_reaching_the_goal_terminates_with_goal_reward(env_id):
    env = gym.make(env_id).unwrapped
    goal = env.layout.goal
    env.reset(seed=0, options={"start": (goal.x - 2.5, goal.y, 0.0)})
    for _ in range(10):
        _, reward, terminated, truncated, info = env.step(0)  # east, straight at the goal
        if terminated:
            break
    assert terminated and not truncated
    assert info["is_success"] and not info["collided"]
    assert info["reward_delay"] == 100.0
    assert info["goal_distance_m"] <= goal.tolerance + 1e-9


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_driving_into_a_shelf_terminates_with_collision_penalty(env_id):
    env = gym.make(env_id, scenario="thesis").unwrapped
    rack = next(b for b in env.layout.obstacles if b.name == "rack_row1_west")
    # below the rack's middle, facing north, 1.5 m from its south face
    start = (0.5 * (rack.xmin + rack.xmax), rack.ymin - 1.5, math.pi / 2)
    env.reset(seed=0, options={"start": start})
    for _ in range(10):
        _, reward, terminated, _, info = env.step(2)  # north, into the rack
        if terminated:
            break
    assert terminated and info["collided"] and not info["is_success"]
    assert info["reward_delay"] == -100.0
    x, y, _ = info["pose"]
    assert y < rack.ymin  # stopped in front of it, never through it


def test_observation_flags():
    env = gym.make(KINEMATIC, observe_heading=True, observe_radio=True).unwrapped
    obs, info = env.reset(seed=2)
    assert obs.shape == (5,)
    assert obs[2] == pytest.approx(info["pose"][2], abs=1e-6)
    assert obs[3] == pytest.approx(info["serving_rsrp_dbm"], abs=1e-3)
    assert obs[4] == info["serving_cell"]
    assert env.observation_space.contains(obs)
    assert env.observation_structure == {"x": 0, "y": 1, "yaw": 2, "serving_rsrp_dbm": 3,
                                         "serving_cell": 4}


@pytest.mark.parametrize("kwargs, match", [
    ({"step_length": 0.0}, "step_length"),
    ({"step_length": float("nan")}, "step_length"),
    ({"render_mode": "human"}, "render_mode"),  # the class: human only via the registry
    ({"render_mode": "rgb_array_list"}, "render_mode"),
    ({"render_view": "follow"}, "render_view"),
    ({"reward_weights": (1, 1)}, "reward_weights"),
    ({"reward_weights": {"delay": 1, "speed": 2}}, "speed"),
    ({"reward_params": {"goal_bonus": 1}}, "goal_bonus"),
    ({"render_width": 0}, "render_width"),
])
def test_invalid_options_raise(kwargs, match):
    from camp_mujoco.envs.camp_nav import CampNavEnv

    with pytest.raises(ValueError, match=match):
        CampNavEnv(**kwargs)


def test_unknown_option_and_reset_option_raise():
    with pytest.raises(TypeError):
        gym.make(KINEMATIC, step_lenght=1.0)
    env = gym.make(KINEMATIC)
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"begin": (1, 1)})


def test_render_fps_is_the_documented_time_lapse():
    from camp_mujoco.envs.camp_nav import RENDER_TIME_LAPSE

    env = gym.make(KINEMATIC, render_mode="rgb_array")
    period = env.unwrapped.robot_params.decision_duration_s
    assert env.metadata["render_fps"] == pytest.approx(RENDER_TIME_LAPSE / period)
    assert env.metadata["render_fps"] >= 2  # a watchable video, one frame per decision


def test_info_fields():
    env = gym.make(KINEMATIC, scenario="three_cell")
    _, info = env.reset(seed=4)
    assert info["rsrp_dbm"].shape == (3,)
    assert info["serving_cell"] == int(np.argmax(info["rsrp_dbm"]))
    _, _, _, _, info = env.step(1)
    for key in ("rsrp_dbm", "serving_cell", "handover", "sinr_db", "throughput_mbps",
                "distance_m", "collided", "reward_delay", "reward_signal", "reward_handover"):
        assert key in info
    assert 0.0 < info["distance_m"] < 2.0
    assert len(HEADINGS_RAD) == 8


@pytest.mark.slow
def test_same_decisions_on_both_backends_end_within_tolerance():
    from camp_mujoco.envs.camp_nav import (BACKEND_HEADING_TOLERANCE_RAD,
                                           BACKEND_POSITION_TOLERANCE_M)

    for seq_seed in range(3):
        actions = np.random.default_rng(seq_seed).integers(8, size=10)
        ends = []
        for env_id in ALL_IDS:
            env = gym.make(env_id, scenario="open_hall").unwrapped
            env.reset(seed=0, options={"start": (20.0, 20.0, 0.0)})
            for action in actions:
                _, _, terminated, _, info = env.step(int(action))
                assert not terminated
            ends.append(info["pose"])
            env.close()
        (xk, yk, yaw_k), (xm, ym, yaw_m) = ends
        assert math.hypot(xk - xm, yk - ym) < BACKEND_POSITION_TOLERANCE_M
        dyaw = (yaw_k - yaw_m + math.pi) % (2 * math.pi) - math.pi
        assert abs(dyaw) < BACKEND_HEADING_TOLERANCE_RAD


# ------------------------------------------------------------- ecosystem checks (#15)
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_close_is_not_final(env_id):
    """Like gymnasium's own envs: close() releases the renderers, the env stays usable."""
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(0)
    first = env.render()
    env.close()
    env.close()  # twice is fine
    assert env.render().shape == first.shape  # rebuilt on demand
    env.close()
    obs, _ = env.reset(seed=0)
    obs2, *_ = env.step(0)
    fresh = gym.make(env_id)
    fresh.reset(seed=0)
    np.testing.assert_array_equal(obs2, fresh.step(0)[0])
    env.close()


def test_human_render_mode_fails_at_make_time_without_pygame():
    try:
        import pygame  # noqa: F401
    except ImportError:
        with pytest.raises(gym.error.DependencyNotInstalled, match="pygame"):
            gym.make(KINEMATIC, render_mode="human")
    else:  # with pygame: gymnasium's HumanRendering over rgb_array frames
        env = gym.make(KINEMATIC, render_mode="human")
        assert env.render_mode == "human"
        env.close()
    for env_id in ALL_IDS:
        assert gym.spec(env_id).entry_point.endswith(("make_camp_nav", "make_camp_nav_mujoco"))


@pytest.mark.parametrize("env_id", ALL_IDS)
@pytest.mark.parametrize("action", [np.array([3]), np.array([[1]]), np.array([1, 2]), True,
                                    np.bool_(False), "2", 8, -1, 2.5, None, np.array(1.5)])
def test_bad_actions_are_the_envs_value_error(env_id, action):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be an int in \[0, 7\]"):
        env.step(action)


@pytest.mark.parametrize("action", [np.int64(2), np.array(2), 2.0, np.uint8(2)])
def test_integer_like_actions_are_accepted(action):
    env = gym.make(KINEMATIC).unwrapped
    env.reset(seed=0)
    a = env.step(action)
    env.reset(seed=0)
    np.testing.assert_array_equal(a[0], env.step(2)[0])


def test_info_has_a_fixed_shape():
    env = gym.make(KINEMATIC, scenario="thesis")
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    cut = 0
    for _ in range(200):
        _, _, terminated, truncated, info = env.step(int(rng.integers(8)))
        assert info["path_serving_rsrp_dbm"].shape == info["path_dt_s"].shape == (75,)
        k = info["path_samples"]
        cut += k < 75
        assert np.all(info["path_dt_s"][k:] == 0.0) and np.all(info["path_dt_s"][:k] > 0)
        if terminated or truncated:
            env.reset()
    assert cut > 0


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_stable_baselines3_check_env_with_render(env_id):
    """SB3's own checker, render check included (runs when stable_baselines3 is installed)."""
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, render_mode="rgb_array")
    sb3.check_env(env.unwrapped, warn=True, skip_render_check=False)
    env.reset(seed=0)  # still usable after the checker closed it
    env.step(0)
    env.close()
