"""Frames inside decisions: the backends' tick hook, `ContinuousFrames`, and `camp video`'s
frame clock (frame count = simulated time x fps, frames from the states the env steps
through, rendering leaves the trajectory bit for bit unchanged)."""

import importlib.util
import math
import sys

import cv2
import gymnasium as gym
import numpy as np
import pytest

import camp_mujoco  # noqa: F401  (registers the env ids)
from camp_mujoco.envs.camp_nav import HEADINGS_RAD
from camp_mujoco.envs.rendering import ContinuousFrames, ticks_per_frame
from camp_mujoco.recording.rollout import RecordingError, make_policy
from camp_mujoco.recording.video import write_frames, write_video
from camp_mujoco.scenario import load_scenario
from camp_mujoco.sim import make_backend

MUJOCO = "camp_mujoco/CampNavMujoco-v0"
KINEMATIC = "camp_mujoco/CampNav-v0"
START = (5.0, 5.0, 0.0)
# east twice (drives), then north (turns 90 deg, then drives)
ACTIONS = (0, 0, 2)


def _read_all(path):
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    fps = cap.get(cv2.CAP_PROP_FPS)
    cap.release()
    return frames, fps


# ------------------------------------------------------------------- the backends' hook
@pytest.mark.parametrize("name", ["mujoco", "kinematic"])
def test_tick_hook_reports_the_results_ticks_bit_for_bit(name):
    sc = load_scenario("default")
    backend = make_backend(name, sc.layout, radio_map=sc.radio_map)
    calls = []
    backend.set_tick_hook(lambda tick, t, pose: calls.append((tick, t, pose)), every=7)
    backend.reset(*START)
    results = [backend.step_decision(float(HEADINGS_RAD[a]), 1.0) for a in ACTIONS]
    backend.close()
    times = np.concatenate([r.times for r in results])
    xy = np.concatenate([r.positions for r in results])
    yaws = np.concatenate([r.yaws for r in results])
    want = list(range(7, len(times) + 1, 7))  # every 7th tick since the reset, across decisions
    assert [c[0] for c in calls] == want and backend.ticks == len(times) == 450
    for tick, t, pose in calls:
        k = tick - 1
        assert t == times[k] and pose == (xy[k, 0], xy[k, 1], yaws[k])


@pytest.mark.parametrize("name", ["mujoco", "kinematic"])
def test_hook_and_rendering_do_not_change_the_backend(name):
    sc = load_scenario("default")

    def run(hooked: bool):
        backend = make_backend(name, sc.layout, radio_map=sc.radio_map)
        if hooked:
            render = getattr(backend, "render", None)
            backend.set_tick_hook(lambda *a: render and render("follow", 64, 48), every=1)
        backend.reset(*START)
        out = [backend.step_decision(float(HEADINGS_RAD[a]), 1.0) for a in ACTIONS]
        odometry = getattr(backend, "odometry_pose", None)
        backend.close()
        return out, odometry

    (plain, odo_plain), (hooked, odo_hooked) = run(False), run(True)
    assert odo_plain == odo_hooked
    for a, b in zip(plain, hooked):
        assert a.pose == b.pose
        for field in ("positions", "yaws", "times", "speeds", "yaw_rates", "v_ref", "omega_ref"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_hook_rejects_bad_input():
    sc = load_scenario("default")
    backend = make_backend("kinematic", sc.layout)
    with pytest.raises(ValueError, match="every must be an int >= 1"):
        backend.set_tick_hook(print, every=0)
    with pytest.raises(TypeError, match="callable"):
        backend.set_tick_hook("not a function")


# ------------------------------------------------------------------------ frame clock
def test_ticks_per_frame_accepts_divisors_of_the_control_rate_only():
    assert ticks_per_frame(10, 50) == 5
    assert ticks_per_frame(50 / 3, 50) == 3
    assert ticks_per_frame(0.5, 50) == 100
    with pytest.raises(ValueError, match="nearest: 50 or 25"):
        ticks_per_frame(30, 50)
    for bad in (0, -1, math.nan, math.inf, 51, True, "10"):
        with pytest.raises(ValueError):
            ticks_per_frame(bad, 50)


# ------------------------------------------------------------------ ContinuousFrames
def test_continuous_frames_mujoco_camera_moves_inside_a_decision():
    env = ContinuousFrames(gym.make(MUJOCO, render_mode="rgb_array", render_width=160,
                                    render_height=120), fps=10)
    assert env.render_mode == "rgb_array_list" and env.metadata["render_fps"] == 10
    env.reset(seed=0, options={"start": START})
    start = env.render()
    assert len(start) == 1 and start[0].shape == (120, 160, 3)
    for action in ACTIONS:
        env.step(action)
        frames = env.render()
        assert len(frames) == 30  # 3 s x 10 fps
        assert all(f.shape == (120, 160, 3) and f.dtype == np.uint8 for f in frames)
        # the follow camera is rendered from the live physics at every frame tick: each
        # frame differs from the one before while the robot drives or turns (the HUD's
        # time alone changes only a corner, so compare the picture below it)
        body = [f[60:].astype(int) for f in frames[:20]]
        assert all(np.abs(b - a).sum() > 0 for a, b in zip(body, body[1:]))
    assert env.render() == []
    env.close()


def test_continuous_frames_do_not_change_the_trajectory():
    def run(wrapped: bool):
        env = gym.make(MUJOCO, render_mode="rgb_array", render_width=96, render_height=64,
                       render_view="follow+map", observe_heading=True, observe_scan=True)
        if wrapped:
            env = ContinuousFrames(env, fps=25)
        obs, info = env.reset(seed=3, options={"start": START})
        if wrapped:
            assert len(env.render()) == 1
        trace = [(obs, info["pose"], None)]
        for action in ACTIONS:
            obs, reward, terminated, truncated, info = env.step(action)
            if wrapped:
                assert len(env.render()) == 75
            trace.append((obs, info["pose"], reward, info["path_serving_rsrp_dbm"],
                          np.concatenate(env.unwrapped._episode["trail"])))
        env.close()
        return trace

    plain, wrapped = run(False), run(True)
    for a, b in zip(plain, wrapped):
        np.testing.assert_array_equal(a[0], b[0])  # obs, lidar scan included
        assert a[1:3] == b[1:3]  # pose, reward: exactly
        for x, y in zip(a[3:], b[3:]):
            np.testing.assert_array_equal(x, y)


def test_continuous_frames_kinematic_map_until_the_episode_ends():
    env = ContinuousFrames(gym.make(KINEMATIC, render_mode="rgb_array", render_width=160,
                                    render_height=120), fps=5, speed=4)
    assert env.metadata["render_fps"] == 20
    env.reset(seed=1, options={"start": START})
    n = len(env.render()) - 1  # the start frame
    rng = np.random.default_rng(0)
    terminated = truncated = False
    frames = []
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(int(rng.integers(8)))
        frames += env.render()
    n += len(frames)
    assert info["collided"] or info["is_success"]  # ended early, off the 3 s grid
    assert n == math.floor(info["time_s"] * 5 + 1e-9)
    assert all(np.abs(b.astype(int) - a).sum() > 0 for a, b in zip(frames[:5], frames[1:6]))
    env.close()


def test_continuous_frames_bad_input():
    with pytest.raises(ValueError, match="render_mode='rgb_array'"):
        ContinuousFrames(gym.make(KINEMATIC))
    env = gym.make(KINEMATIC, render_mode="rgb_array")
    with pytest.raises(ValueError, match="fps must be a finite number > 0"):
        ContinuousFrames(env, fps=-1)
    with pytest.raises(ValueError, match="50 / k"):
        ContinuousFrames(env, fps=30)
    with pytest.raises(ValueError, match="speed must be"):
        ContinuousFrames(env, speed=0)


def test_continuous_frames_through_save_video_and_write_frames(tmp_path):
    from gymnasium.utils.save_video import save_video

    env = ContinuousFrames(gym.make(KINEMATIC, render_mode="rgb_array", render_width=160,
                                    render_height=120), fps=10, speed=2)
    env.reset(seed=0, options={"start": START})
    env.step(0)
    frames = env.render()
    assert len(frames) == 31
    fps = env.metadata["render_fps"]
    save_video(frames, str(tmp_path / "gym"), fps=fps, name_prefix="clip")
    (gym_file,) = (tmp_path / "gym").iterdir()
    read, read_fps = _read_all(gym_file)
    assert len(read) == 31 and read_fps == pytest.approx(20)
    out = write_frames(tmp_path / "clip.webm", frames, fps)
    read, read_fps = _read_all(tmp_path / "clip.webm")
    assert out["frames"] == len(read) == 31 and read_fps == pytest.approx(20)
    env.close()


# ------------------------------------------------------------------------ camp video
@pytest.fixture(scope="module")
def mujoco_spec():
    spec = make_policy(planner="astar", backend="mujoco")
    yield spec
    spec.env.close()


@pytest.mark.parametrize("fps, speed", [(10, 1), (5, 3)])
def test_video_frames_equal_simulated_time_times_fps(mujoco_spec, tmp_path, fps, speed):
    path = tmp_path / "run.webm"
    out = write_video(path, mujoco_spec.env, mujoco_spec.policy, start=START, max_decisions=2,
                      fps=fps, speed=speed, size=(320, 160), progress=False)
    assert out["sim_time_s"] == pytest.approx(6.0)
    assert out["frames"] == round(out["sim_time_s"] * fps)
    assert out["playback_fps"] == fps * speed
    frames, read_fps = _read_all(path)
    assert len(frames) == out["frames"] and read_fps == pytest.approx(fps * speed)
    # the camera half follows the robot: consecutive frames differ below the HUD
    cams = [f[80:, :160].astype(int) for f in frames]
    assert all(np.abs(b - a).sum() > 0 for a, b in zip(cams, cams[1:]))


def test_video_poses_match_a_rollout_without_video(mujoco_spec, tmp_path):
    from camp_mujoco.recording.rollout import iter_rollout

    env, policy = mujoco_spec.env, mujoco_spec.policy
    plain = [(s.pose, s.positions.copy()) for s in iter_rollout(env, policy, start=START,
                                                                max_decisions=3)]
    seen = []

    def watching(obs):
        seen.append((tuple(env.unwrapped.pose), np.concatenate(env.unwrapped._episode["trail"])))
        return policy(obs)

    write_video(tmp_path / "run.webm", env, watching, start=START, max_decisions=3, fps=25,
                size=(128, 64), progress=False)
    seen.append((tuple(env.unwrapped.pose), np.concatenate(env.unwrapped._episode["trail"])))
    trails = [np.concatenate([p for _, p in plain[:i + 1]]) for i in range(len(plain))]
    assert [p for p, _ in seen] == [p for p, _ in plain]
    for (_, got), want in zip(seen, trails):
        np.testing.assert_array_equal(got, want)


def test_video_top_down_camera_and_deprecated_alias(mujoco_spec, tmp_path):
    with pytest.warns(DeprecationWarning, match="frames_per_decision"):
        out = write_video(tmp_path / "a.webm", mujoco_spec.env, mujoco_spec.policy,
                          start=START, max_decisions=1, frames_per_decision=6,
                          camera="top_down", size=(160, 96), progress=False)
    assert out["fps"] == 2.0 and out["frames"] == 6 and out["camera"] == "top_down"


@pytest.mark.parametrize("kwargs, match", [
    ({"fps": -1}, "fps must be a finite number > 0"),
    ({"fps": 0}, "fps must be a finite number > 0"),
    ({"fps": math.nan}, "fps must be a finite number > 0"),
    ({"fps": 30}, "nearest: 50 or 25"),
    ({"speed": -2}, "speed must be a finite number > 0"),
    ({"speed": math.inf}, "speed must be a finite number > 0"),
    ({"fps": 50, "speed": 10}, "playback rate"),
    ({"fps": 10, "frames_per_decision": 6}, "not both"),
    ({"frames_per_decision": 0}, "frames_per_decision must be an int >= 1"),
    ({"camera": "overview"}, "camera 'overview'"),
    ({"encoder": "ffmpeg"}, "encoder 'ffmpeg'"),
])
def test_video_bad_input_is_a_clear_error_and_leaves_nothing(mujoco_spec, tmp_path, kwargs,
                                                             match):
    with pytest.raises(RecordingError, match=match):
        write_video(tmp_path / "run.webm", mujoco_spec.env, mujoco_spec.policy,
                    size=(128, 64), progress=False, **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_opencv_cannot_write_mp4(mujoco_spec, tmp_path):
    with pytest.raises(RecordingError, match="OpenCV cannot write H.264"):
        write_video(tmp_path / "run.mp4", mujoco_spec.env, mujoco_spec.policy,
                    encoder="opencv")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- encoders
def _clip(n=12, size=(128, 64)):
    w, h = size
    frames = []
    for i in range(n):
        f = np.zeros((h, w, 3), np.uint8)
        f[:, :, 0] = 40
        cv2.circle(f, (10 + 8 * i, h // 2), 8, (255, 255, 255), -1)
        frames.append(f)
    return frames


@pytest.mark.parametrize("name, encoder, codec", [
    ("clip.webm", "pyav", "pyav:libvpx-vp9"),
    ("clip.mp4", "pyav", "pyav:libx264"),
    ("clip.webm", "opencv", "opencv:vp9"),
    ("clip.webm", "opencv-vp8", "opencv:vp8"),
])
def test_each_encoder_writes_a_readable_clip(tmp_path, name, encoder, codec):
    if encoder == "pyav":
        pytest.importorskip("av")
    out = write_frames(tmp_path / name, _clip(), 12.5, encoder=encoder)
    frames, fps = _read_all(tmp_path / name)
    assert out["encoder"] == codec and out["frames"] == len(frames) == 12
    assert fps == pytest.approx(12.5, abs=0.01) and frames[0].shape == (64, 128, 3)
    # the moving disc is where it was drawn (lossy, so roughly)
    assert frames[-1][32, 10 + 8 * 11].min() > 150 and frames[-1][32, 10].max() < 120


def test_write_frames_bad_input_leaves_nothing(tmp_path):
    with pytest.raises(RecordingError, match="no frames"):
        write_frames(tmp_path / "a.webm", [], 10)
    with pytest.raises(RecordingError, match="differs from the first"):
        write_frames(tmp_path / "a.webm", [np.zeros((64, 128, 3), np.uint8),
                                           np.zeros((64, 96, 3), np.uint8)], 10)
    with pytest.raises(RecordingError, match="uint8 RGB"):
        write_frames(tmp_path / "a.webm", [np.zeros((64, 128), np.uint8)], 10)
    with pytest.raises(RecordingError, match="fps must be"):
        write_frames(tmp_path / "a.webm", _clip(), -5)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra, message", [
    (["--fps", "30"], "nearest: 50 or 25"),
    (["--fps", "10", "--frames-per-decision", "6"], "not both"),
    (["--encoder", "opencv", "-o", "{tmp}/x.mp4"], "OpenCV cannot write H.264"),
])
def test_camp_video_input_errors_are_one_line_exit_2(tmp_path, capsys, extra, message):
    from camp_mujoco.cli import main

    argv = ["video", "--planner", "astar", "-o", "{tmp}/x.webm", *extra]
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("camp: error:") and message in err and "\n" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flag, value", [("--fps", "-1"), ("--fps", "nan"), ("--speed", "0")])
def test_camp_video_rejects_non_positive_rates_at_parse_time(tmp_path, capsys, flag, value):
    from camp_mujoco.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["video", "--planner", "astar", flag, value, "-o", str(tmp_path / "x.webm")])
    assert exc.value.code == 2
    assert "must be a finite number > 0" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_encoder_choice_with_and_without_pyav(monkeypatch):
    from camp_mujoco.recording.video import fast_webm_encoder, resolve_encoder

    if importlib.util.find_spec("av") is not None:
        assert resolve_encoder("a.webm") == resolve_encoder("a.mp4") == "pyav"
    assert resolve_encoder("a.webm", "opencv") == "opencv"
    assert resolve_encoder("a.webm", "opencv-vp8") == "opencv-vp8"
    with pytest.raises(RecordingError, match="cannot write H.264"):
        resolve_encoder("a.mp4", "opencv-vp8")
    if importlib.util.find_spec("av") is not None:
        assert fast_webm_encoder() == "pyav"
    monkeypatch.setitem(sys.modules, "av", None)  # `import av` now raises ImportError
    assert resolve_encoder("a.webm") == "opencv"  # the no-extra fallback
    assert fast_webm_encoder() == "opencv-vp8"  # the main job's choice without the extra
    with pytest.raises(RecordingError, match=r"camp-mujoco\[video\]"):
        resolve_encoder("a.webm", "pyav")
    with pytest.raises(RecordingError, match=r"camp-mujoco\[video\]"):
        resolve_encoder("a.mp4")
