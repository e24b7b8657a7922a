"""Videos: reopen with OpenCV (frame count, size, fps); bad input leaves no file."""

import importlib.util
import sys

import cv2
import pytest

from camp_mujoco.recording.rollout import RecordingError, make_policy
from camp_mujoco.recording.video import write_video


@pytest.fixture(scope="module")
def mujoco_spec():
    spec = make_policy(planner="astar", backend="mujoco")
    yield spec
    spec.env.close()


def test_webm_reopens_with_expected_frames_size_fps(mujoco_spec, tmp_path):
    path, still = tmp_path / "run.webm", tmp_path / "still.png"
    out = write_video(path, mujoco_spec.env, mujoco_spec.policy, start=(5.0, 5.0, 0.0),
                      max_decisions=2, fps=1.0, size=(320, 160), progress=False,
                      still=still)
    assert out["frames"] == 2 * 3 and out["fps"] == pytest.approx(1.0)
    assert out["sim_time_s"] == pytest.approx(6.0)
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(1.0)
    assert (cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (320, 160)
    n = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        assert frame.shape == (160, 320, 3)
        n += 1
    cap.release()
    assert n == out["frames"]
    image = cv2.imread(str(still))
    assert image.shape == (160, 320, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.webm", "still.png"]


def test_bad_extension_and_path_leave_nothing(mujoco_spec, tmp_path):
    env, policy = mujoco_spec.env, mujoco_spec.policy
    with pytest.raises(RecordingError, match="unknown video extension '.avi'"):
        write_video(tmp_path / "run.avi", env, policy)
    with pytest.raises(RecordingError, match="does not exist"):
        write_video(tmp_path / "no" / "run.webm", env, policy)
    with pytest.raises(RecordingError, match="size"):
        write_video(tmp_path / "run.webm", env, policy, size=(321, 160))
    assert list(tmp_path.iterdir()) == []


def test_mp4_without_pyav_names_the_extra(mujoco_spec, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "av", None)  # `import av` now raises ImportError
    with pytest.raises(RecordingError, match=r"camp-mujoco\[video\]"):
        write_video(tmp_path / "run.mp4", mujoco_spec.env, mujoco_spec.policy)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(importlib.util.find_spec("av") is None, reason="needs PyAV (video extra)")
def test_mp4_with_pyav(mujoco_spec, tmp_path):
    path = tmp_path / "run.mp4"
    out = write_video(path, mujoco_spec.env, mujoco_spec.policy, start=(5.0, 5.0, 0.0),
                      max_decisions=1, fps=1.0, size=(320, 160), progress=False)
    cap = cv2.VideoCapture(str(path))
    assert cap.get(cv2.CAP_PROP_FRAME_COUNT) == out["frames"] == 3


def test_error_during_rollout_leaves_no_file(mujoco_spec, tmp_path):
    def failing(obs):
        raise RuntimeError("policy broke")

    with pytest.raises(RuntimeError, match="policy broke"):
        write_video(tmp_path / "run.webm", mujoco_spec.env, failing, max_decisions=2,
                    size=(320, 160), progress=False)
    assert list(tmp_path.iterdir()) == []


def test_video_needs_the_mujoco_env(tmp_path):
    spec = make_policy(planner="astar", backend="kinematic")
    with pytest.raises(RecordingError, match="MuJoCo"):
        write_video(tmp_path / "run.webm", spec.env, spec.policy)
    spec.env.close()
