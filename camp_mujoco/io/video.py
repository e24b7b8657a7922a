"""Videos of a rollout: the MuJoCo follow camera and the top-down map side by side, with a HUD.

Timing: a decision lasts ``decision_duration_s`` (3 s) of simulated time and is shown as
``frames_per_decision`` frames, so ``fps = frames_per_decision / decision_duration_s`` and
the video plays in simulated time (plus one frame for the start). The map panel is
animated along the decision's per-tick positions (headings reconstructed, see
`camp_mujoco.io.rollout`); the camera panel can only show MuJoCo's current state, so it
is rendered at each decision's end and shown until the next one ends (it updates once per
decision, on the decision's last frame). HUD per frame: simulated time and serving RSRP
along the path (the env's 40 ms samples); serving cell, handovers, last reward and return
update at decision ends.

Formats, by extension: ``.webm`` (VP9, OpenCV; plays in browsers; the default) and ``.mp4``
(H.264 through PyAV, the optional extra ``camp-mujoco[video]``).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from camp_mujoco.io.atomic import atomic_path
from camp_mujoco.io.rollout import RecordingError, check_output, iter_rollout

__all__ = ["write_video", "VIDEO_SUFFIXES", "VideoFrames"]

VIDEO_SUFFIXES = (".webm", ".mp4")
_PYAV_HINT = ("H.264 .mp4 needs PyAV: pip install 'camp-mujoco[video]' (or pip install av); "
              "or write .webm (VP9) instead")


class _OpenCVWriter:
    def __init__(self, path: Path, fps: float, size: tuple[int, int]):
        import cv2

        self._cv2 = cv2
        self._w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"VP90"), fps, size)
        if not self._w.isOpened():  # pragma: no cover - the wheel has VP9
            raise RecordingError(f"{path}: OpenCV cannot open a VP9 writer")

    def write(self, rgb: np.ndarray) -> None:
        self._w.write(self._cv2.cvtColor(rgb, self._cv2.COLOR_RGB2BGR))

    def close(self) -> None:
        self._w.release()


class _PyAVWriter:
    def __init__(self, path: Path, fps: float, size: tuple[int, int]):
        from fractions import Fraction

        import av

        self._av = av
        self._container = av.open(str(path), mode="w", format="mp4")
        self._stream = self._container.add_stream("libx264",
                                                  rate=Fraction(fps).limit_denominator(1000))
        self._stream.width, self._stream.height = size
        self._stream.pix_fmt = "yuv420p"

    def write(self, rgb: np.ndarray) -> None:
        frame = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)

    def close(self) -> None:
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()


#: Largest frame [px]: the follow camera fills half the width, and MuJoCo renders it in
#: the scene's off-screen buffer of 1280 x 960 (``sim/scene.py``).
MAX_VIDEO_SIZE = (2560, 960)


def check_video_size(width: int, height: int) -> None:
    """Raise `RecordingError` unless 64 <= width <= 2560 and 32 <= height <= 960, both even."""
    max_w, max_h = MAX_VIDEO_SIZE
    if not (64 <= width <= max_w and 32 <= height <= max_h) or width % 2 or height % 2:
        raise RecordingError(f"video size {width}x{height}: width 64..{max_w} and height "
                             f"32..{max_h} px, both even (the camera half renders in MuJoCo's "
                             f"{max_w // 2} x {max_h} off-screen buffer)")


def _open_writer(path: Path, fps: float, size: tuple[int, int]):
    if path.suffix.lower() == ".mp4":
        return _PyAVWriter(path, fps, size)
    return _OpenCVWriter(path, fps, size)


def _check_pyav(path: Path) -> None:
    if path.suffix.lower() == ".mp4":
        try:
            import av  # noqa: F401
        except ImportError:
            raise RecordingError(f"{path}: {_PYAV_HINT}") from None


class VideoFrames:
    """Builds the side-by-side frames of one rollout (camera | map, HUD on the map)."""

    def __init__(self, env, width: int, height: int):
        from camp_mujoco.viz.map_view import MapCanvas

        u = self.env = env.unwrapped
        if getattr(u, "backend_name", None) != "mujoco":
            raise RecordingError("video needs the MuJoCo env (the camera panel); "
                                 "use backend 'mujoco'")
        self.width, self.height = width, height
        self.camera_w = width // 2
        self.map_w = width - self.camera_w
        layout = u.layout
        px_per_m = min(self.map_w / layout.width, height / layout.depth)
        self.canvas = MapCanvas(layout, u.radio_map, u.scenario.base_stations,
                                px_per_m=max(px_per_m, 4.0))
        self.trail: list[np.ndarray] = []
        self.camera = None

    def render_camera(self) -> None:
        frame = self.env.backend.render("follow", width=self.camera_w, height=self.height)
        self.camera = np.ascontiguousarray(frame)

    def frame(self, trail_tail: np.ndarray, pose, hud: list[str]) -> np.ndarray:
        from camp_mujoco.envs.rendering import draw_hud, fit

        image = self.canvas.base.copy()
        path = np.concatenate(self.trail + [trail_tail]) if self.trail else trail_tail
        self.canvas.draw_path(image, path, (255, 255, 255), 2)
        self.canvas.draw_robot(image, float(pose[0]), float(pose[1]), float(pose[2]), (0, 0, 0))
        panel = draw_hud(fit(image, self.map_w, self.height), hud)
        return np.concatenate([self.camera, panel], axis=1)


def _hud(t: float, rsrp: float, state: dict) -> list[str]:
    return [f"t {t:6.1f} s   decision {state['decision']}",
            f"RSRP {rsrp:7.1f} dBm   cell {state['cell']}",
            f"handovers {state['handovers']}",
            f"reward {state['reward']:+7.2f}   return {state['return']:8.2f}"]


def write_video(path: str | os.PathLike, env, policy, *, seed: int | None = None, start=None,
                max_decisions: int | None = None, frames_per_decision: int = 6,
                size: tuple[int, int] = (1280, 480), progress: bool | None = None,
                still: str | os.PathLike | None = None) -> dict:
    """Roll ``policy`` out in the MuJoCo ``env`` and write the video to ``path`` (atomically).

    Args:
        path: ``.webm`` (VP9, OpenCV) or ``.mp4`` (H.264, needs the ``video`` extra: PyAV).
        env: a ``camp_mujoco/CampNavMujoco-v0`` env.
        policy: ``obs -> action``.
        seed, start, max_decisions: as `iter_rollout`.
        frames_per_decision: frames per 3 s decision (fps = this / decision duration).
        size: (width, height) of the whole frame [px]; even numbers.
        progress: tqdm bar (None: only on a terminal).
        still: optionally also write the last frame as a PNG here.

    Returns ``frames``, ``fps``, ``size``, ``decisions``, ``bytes``, ``seconds``,
    ``sim_time_s``. Raises `RecordingError` (bad path, extension, missing PyAV, bad size)
    before rolling out; on any error no partial file is left.
    """
    import cv2
    from tqdm import tqdm

    path = check_output(path, VIDEO_SUFFIXES, "video")
    _check_pyav(path)
    if still is not None:
        still = check_output(still, (".png",), "still image")
    if isinstance(frames_per_decision, bool) or not isinstance(frames_per_decision, int) \
            or frames_per_decision < 1:
        raise RecordingError(f"frames_per_decision must be an int >= 1, got {frames_per_decision!r}")
    width, height = (int(v) for v in size)
    check_video_size(width, height)
    began = time.perf_counter()
    frames_out = VideoFrames(env, width, height)
    u = frames_out.env
    duration = float(u.robot_params.decision_duration_s)
    fps = frames_per_decision / duration
    steps = iter_rollout(env, policy, seed=seed, start=start, max_decisions=max_decisions)
    n_frames, decisions, last = 0, 0, None
    with atomic_path(path) as tmp:
        writer = _open_writer(tmp, fps, (width, height))
        try:
            first = next(steps)
            info = first.info
            state = {"decision": 0, "cell": info["serving_cell_name"],
                     "handovers": info["handover_count"], "reward": 0.0, "return": 0.0}
            frames_out.render_camera()
            last = frames_out.frame(first.positions, first.pose,
                                    _hud(first.time_s, info["serving_rsrp_dbm"], state))
            writer.write(last)
            n_frames = 1
            frames_out.trail.append(first.positions)
            bar = tqdm(total=max_decisions, unit="decision", desc=f"video {path.name}",
                       disable=None if progress is None else not progress, leave=False)
            for step in steps:
                decisions += 1
                info = step.info
                n = len(step.times)
                dt = np.asarray(info["path_dt_s"], float)
                sample_t = step.time_s - dt.sum() + np.cumsum(dt)  # end of each sample
                sample_rsrp = np.asarray(info["path_serving_rsrp_dbm"], float)
                for j in range(1, frames_per_decision + 1):
                    k = max(0, min(n - 1, int(round(j * n / frames_per_decision)) - 1))
                    t = float(step.times[k])
                    if j == frames_per_decision:  # the decision's end: camera and state
                        frames_out.render_camera()
                        state = {"decision": step.index, "cell": info["serving_cell_name"],
                                 "handovers": info["handover_count"], "reward": step.reward,
                                 "return": step.return_}
                        rsrp, pose = info["serving_rsrp_dbm"], step.pose
                    else:
                        i = min(int(np.searchsorted(sample_t, t - 1e-9)), len(sample_rsrp) - 1)
                        rsrp = float(sample_rsrp[i])
                        pose = (*step.positions[k], step.yaws[k])
                    last = frames_out.frame(step.positions[:k + 1], pose,
                                            _hud(t, rsrp, dict(state, decision=step.index)))
                    writer.write(last)
                    n_frames += 1
                frames_out.trail.append(step.positions)
                bar.update(1)
            bar.close()
        finally:
            writer.close()
    if still is not None and last is not None:
        from camp_mujoco.io.atomic import atomic_write_bytes

        ok, png = cv2.imencode(".png", cv2.cvtColor(last, cv2.COLOR_RGB2BGR))
        atomic_write_bytes(still, png.tobytes())
    return {"path": str(path), "frames": n_frames, "fps": fps, "size": (width, height),
            "decisions": decisions, "bytes": path.stat().st_size,
            "seconds": time.perf_counter() - began,
            "sim_time_s": float(u._episode["time_s"])}
