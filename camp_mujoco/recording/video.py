"""Videos of a rollout: a MuJoCo camera and the top-down map side by side, with a HUD.

Timing: frames are taken at a fixed rate in simulated time, ``fps`` frames per simulated
second (default 10, every 5th 50 Hz control tick; ``fps`` must be ``50 / k``), inside every
3 s decision: the MuJoCo backend calls a hook at those ticks
(`camp_mujoco.sim.base.Backend.set_tick_hook`) and the camera is rendered there, from the
live physics state, while the map panel draws the robot at the same tick's pose. Frame
``n`` shows simulated time ``n / fps``, so an episode of ``T`` simulated seconds is
``floor(T * fps)`` frames. The video plays them at ``fps * speed`` frames per second:
``speed`` 1 is real time, 4 a 4x time-lapse. HUD per frame: simulated time and serving RSRP
(the env's 40 ms samples along the path); decision, serving cell, handovers, last reward
and return update on each decision's last frame. Rendering does not change the trajectory
(the same poses, bit for bit, with and without video; tested).

Encoders (``encoder=``): ``"pyav"`` (the optional extra ``camp-mujoco[video]``): ``.webm``
is VP9 with libvpx's real-time settings (``deadline=realtime``, ``cpu-used=8``,
``row-mt=1``, constant quality ``crf=32``), ``.mp4`` is H.264 (libx264 ``preset=veryfast``,
``crf=23``, yuv420p, ``+faststart``), both play in browsers. ``"opencv"``: ``.webm`` VP9
from the headless OpenCV wheel, no extra needed but libvpx's default (slow) settings,
which OpenCV does not expose (opencv/opencv#24570); it cannot write H.264.
``"opencv-vp8"``: ``.webm`` VP8 from the same wheel, about 4-10x faster than its VP9 and
still browser-playable, at larger files (`fast_webm_encoder` picks it when PyAV is
missing). ``"auto"`` (default): PyAV when it is installed, else OpenCV VP9 for ``.webm``.
Measured speeds: ``benchmarks/results/video_encode.md``.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np

from camp_mujoco.files.atomic import atomic_path
from camp_mujoco.recording.rollout import RecordingError, check_output, iter_rollout

__all__ = ["write_video", "write_frames", "open_video_writer", "resolve_encoder",
           "check_video_size", "fast_webm_encoder", "VIDEO_SUFFIXES", "ENCODERS", "VIDEO_CAMERAS", "DEFAULT_FPS",
           "MAX_PLAYBACK_FPS", "VideoFrames"]

VIDEO_SUFFIXES = (".webm", ".mp4")
ENCODERS = ("auto", "pyav", "opencv", "opencv-vp8")
VIDEO_CAMERAS = ("follow", "top_down")  #: the MuJoCo camera of the left panel
DEFAULT_FPS = 10.0  #: frames per simulated second
MAX_PLAYBACK_FPS = 240.0  #: frames per second of playback (fps x speed), at most
_TIME_EPS_S = 1e-6
_PYAV_HINT = ("H.264 .mp4 needs PyAV: pip install 'camp-mujoco[video]' (or pip install av); "
              "or write .webm (VP9) instead")

#: PyAV codec and options per suffix: real-time VP9 and fast H.264, both browser-playable.
PYAV_CODECS = {
    ".webm": ("webm", "libvpx-vp9", {"deadline": "realtime", "cpu-used": "8", "row-mt": "1",
                                     "crf": "32", "b": "0"}),
    ".mp4": ("mp4", "libx264", {"preset": "veryfast", "crf": "23"}),
}


class _OpenCVWriter:
    def __init__(self, path: Path, fps: float, size: tuple[int, int], codec: str = "vp9"):
        import cv2

        self.name = f"opencv:{codec}"
        self._cv2 = cv2
        fourcc = {"vp9": "VP90", "vp8": "VP80"}[codec]
        self._w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, size)
        if not self._w.isOpened():  # pragma: no cover - the wheel has VP8 and VP9
            raise RecordingError(f"{path}: OpenCV cannot open a {codec.upper()} writer")

    def write(self, rgb: np.ndarray) -> None:
        self._w.write(self._cv2.cvtColor(rgb, self._cv2.COLOR_RGB2BGR))

    def close(self) -> None:
        self._w.release()


class _PyAVWriter:
    def __init__(self, path: Path, fps: float, size: tuple[int, int], suffix: str):
        import av

        fmt, codec, options = PYAV_CODECS[suffix]
        self.name = f"pyav:{codec}"
        self._av = av
        self._container = av.open(str(path), mode="w", format=fmt,
                                  options={"movflags": "+faststart"} if fmt == "mp4" else {})
        try:
            self._stream = self._container.add_stream(
                codec, rate=Fraction(fps).limit_denominator(1000), options=dict(options))
            self._stream.width, self._stream.height = size
            self._stream.pix_fmt = "yuv420p"
        except Exception:
            self._container.close()
            raise

    def write(self, rgb: np.ndarray) -> None:
        frame = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)

    def close(self) -> None:
        try:
            for packet in self._stream.encode():
                self._container.mux(packet)
        finally:
            self._container.close()


#: Largest frame [px]: the camera fills half the width, and MuJoCo renders it in the
#: scene's off-screen buffer of 1280 x 960 (``sim/scene.py``).
MAX_VIDEO_SIZE = (2560, 960)


def check_video_size(width: int, height: int) -> None:
    """Raise `RecordingError` unless 64 <= width <= 2560 and 32 <= height <= 960, both even."""
    max_w, max_h = MAX_VIDEO_SIZE
    if not (64 <= width <= max_w and 32 <= height <= max_h) or width % 2 or height % 2:
        raise RecordingError(f"video size {width}x{height}: width 64..{max_w} and height "
                             f"32..{max_h} px, both even (the camera half renders in MuJoCo's "
                             f"{max_w // 2} x {max_h} off-screen buffer)")


def _has_pyav() -> bool:
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True


def fast_webm_encoder() -> str:
    """The fastest ``.webm`` encoder installed: ``"pyav"`` (real-time VP9, the ``video``
    extra) or else ``"opencv-vp8"`` (core dependencies only)."""
    return "pyav" if _has_pyav() else "opencv-vp8"


def resolve_encoder(path: str | os.PathLike, encoder: str = "auto") -> str:
    """``"pyav"``, ``"opencv"`` or ``"opencv-vp8"``: the encoder that writes ``path`` (its suffix) for
    ``encoder`` (one of `ENCODERS`). Raises `RecordingError` for an unknown encoder, a
    missing PyAV where it is needed (``.mp4``, or ``encoder="pyav"``) and OpenCV asked for
    ``.mp4`` (it has no H.264)."""
    suffix = Path(path).suffix.lower()
    if encoder not in ENCODERS:
        raise RecordingError(f"encoder {encoder!r}: use one of {', '.join(ENCODERS)}")
    if encoder in ("opencv", "opencv-vp8"):
        if suffix == ".mp4":
            raise RecordingError(f"{path}: OpenCV cannot write H.264 .mp4 (its wheel has no "
                                 "x264); use encoder 'pyav' or write .webm")
        return encoder
    if _has_pyav():
        return "pyav"
    if encoder == "pyav" or suffix == ".mp4":
        raise RecordingError(f"{path}: {_PYAV_HINT}")
    return "opencv"


def open_video_writer(path: str | os.PathLike, fps: float, size: tuple[int, int],
                      encoder: str = "auto"):
    """A writer of RGB uint8 frames (``size`` = (width, height) [px], even) to ``path``
    (``.webm`` or ``.mp4``) playing at ``fps`` frames per second: ``write(rgb)``,
    ``close()``, ``name`` (e.g. ``"pyav:libvpx-vp9"``). Not atomic: callers write to an
    `atomic_path`. Raises `RecordingError` as `resolve_encoder`."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise RecordingError(f"{path}: unknown video extension {path.suffix or '(none)'!r}; "
                             f"use one of {', '.join(VIDEO_SUFFIXES)}")
    kind = resolve_encoder(path, encoder)
    if kind == "pyav":
        return _PyAVWriter(path, fps, size, suffix)
    return _OpenCVWriter(path, fps, size, codec="vp8" if kind == "opencv-vp8" else "vp9")


def _check_rate(name: str, value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or value <= 0:
        raise RecordingError(f"{name} must be a finite number > 0 ({what}), got {value!r}")
    return float(value)


def _check_playback(fps: float) -> None:
    if not 0 < fps <= MAX_PLAYBACK_FPS:
        raise RecordingError(f"playback rate fps x speed = {fps:g} frames/s: must be in "
                             f"(0, {MAX_PLAYBACK_FPS:g}]")


def write_frames(path: str | os.PathLike, frames, fps: float, *, encoder: str = "auto") -> dict:
    """Write RGB uint8 ``frames`` (an iterable of (H, W, 3) arrays of one even size, e.g.
    the lists of `camp_mujoco.envs.rendering.ContinuousFrames`) to ``path`` (``.webm`` /
    ``.mp4``, atomically) playing at ``fps`` frames per second. Returns ``path``,
    ``frames``, ``size``, ``encoder``, ``bytes``. Raises `RecordingError` on bad input; no
    partial file is left."""
    path = check_output(path, VIDEO_SUFFIXES, "video")
    resolve_encoder(path, encoder)
    fps = _check_rate("fps", fps, "frames per second of playback")
    _check_playback(fps)
    n, size, writer = 0, None, None
    with atomic_path(path) as tmp:
        try:
            for frame in frames:
                frame = np.asarray(frame)
                if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
                    raise RecordingError(f"frame {n}: expected (H, W, 3) uint8 RGB, got "
                                         f"{frame.shape} {frame.dtype}")
                if writer is None:
                    size = (frame.shape[1], frame.shape[0])
                    check_video_size(*size)
                    writer = open_video_writer(tmp, fps, size, encoder)
                elif (frame.shape[1], frame.shape[0]) != size:
                    raise RecordingError(f"frame {n}: size {frame.shape[1]}x{frame.shape[0]} "
                                         f"differs from the first frame's {size[0]}x{size[1]}")
                writer.write(frame)
                n += 1
            if writer is None:
                raise RecordingError(f"{path}: no frames to write")
        finally:
            if writer is not None:
                writer.close()
    return {"path": str(path), "frames": n, "size": size, "encoder": writer.name,
            "bytes": path.stat().st_size}


class VideoFrames:
    """Builds the side-by-side frames of one rollout: a MuJoCo camera image | the map with
    the trail, the robot and the HUD."""

    def __init__(self, env, width: int, height: int, camera: str = "follow"):
        from camp_mujoco.viz.map_view import MapCanvas

        u = self.env = env.unwrapped
        if getattr(u, "backend_name", None) != "mujoco":
            raise RecordingError("video needs the MuJoCo env (the camera panel); "
                                 "use backend 'mujoco'")
        if camera not in VIDEO_CAMERAS:
            raise RecordingError(f"camera {camera!r}: use one of {', '.join(VIDEO_CAMERAS)}")
        self.camera = camera
        self.width, self.height = width, height
        self.camera_w = width // 2
        self.map_w = width - self.camera_w
        layout = u.layout
        px_per_m = min(self.map_w / layout.width, height / layout.depth)
        self.canvas = MapCanvas(layout, u.radio_map, u.scenario.base_stations,
                                px_per_m=max(px_per_m, 4.0))
        self.trail: list[np.ndarray] = []

    def frame(self, camera_image: np.ndarray, trail_tail: np.ndarray, pose,
              hud: list[str]) -> np.ndarray:
        """(height, width, 3) RGB: ``camera_image`` (height, width // 2, 3) beside the map
        with the finished decisions' trail + ``trail_tail`` (n, 2) [m], the robot at
        ``pose`` (x [m], y [m], yaw [rad]) and the ``hud`` lines."""
        from camp_mujoco.envs.rendering import draw_hud, fit

        image = self.canvas.base.copy()
        path = np.concatenate(self.trail + [trail_tail]) if self.trail else trail_tail
        self.canvas.draw_path(image, path, (255, 255, 255), 2)
        self.canvas.draw_robot(image, float(pose[0]), float(pose[1]), float(pose[2]), (0, 0, 0))
        panel = draw_hud(fit(image, self.map_w, self.height), hud)
        return np.concatenate([np.ascontiguousarray(camera_image), panel], axis=1)


def _hud(t: float, rsrp: float, state: dict) -> list[str]:
    return [f"t {t:6.1f} s   decision {state['decision']}",
            f"RSRP {rsrp:7.1f} dBm   cell {state['cell']}",
            f"handovers {state['handovers']}",
            f"reward {state['reward']:+7.2f}   return {state['return']:8.2f}"]


def write_video(path: str | os.PathLike, env, policy, *, seed: int | None = None, start=None,
                max_decisions: int | None = None, fps: float | None = None,
                speed: float = 1.0, frames_per_decision: int | None = None,
                size: tuple[int, int] = (1280, 480), camera: str = "follow",
                encoder: str = "auto", progress: bool | None = None,
                still: str | os.PathLike | None = None) -> dict:
    """Roll ``policy`` out in the MuJoCo ``env`` and write the video to ``path`` (atomically).

    Args:
        path: ``.webm`` (VP9) or ``.mp4`` (H.264, needs the ``video`` extra: PyAV).
        env: a ``camp_mujoco/CampNavMujoco-v0`` env.
        policy: ``obs -> action``.
        seed, start, max_decisions: as `iter_rollout`.
        fps: frames per simulated second, ``control_rate_hz / k`` (default `DEFAULT_FPS`,
            10: every 5th 50 Hz tick).
        speed: playback speed-up > 0: the video plays at ``fps * speed`` frames per second
            (1: real time; at most `MAX_PLAYBACK_FPS` frames per second).
        frames_per_decision: deprecated, use ``fps``: ``fps = frames_per_decision /
            decision_duration_s``; not together with ``fps``.
        size: (width, height) of the whole frame [px]; even numbers.
        camera: the left panel's MuJoCo camera, ``"follow"`` or ``"top_down"``.
        encoder: ``"auto"``, ``"pyav"`` or ``"opencv"`` (see the module docstring).
        progress: tqdm bar (None: only on a terminal).
        still: optionally also write the last frame as a PNG here.

    Returns ``path``, ``frames``, ``fps`` (simulated), ``speed``, ``playback_fps``, ``size``,
    ``camera``, ``encoder`` (e.g. ``"pyav:libvpx-vp9"``), ``decisions``, ``bytes``,
    ``seconds`` (wall time), ``sim_time_s``. Raises `RecordingError` (bad path, extension,
    encoder, missing PyAV, fps, speed, size, camera) before rolling out; on any error no
    partial file is left.
    """
    import cv2
    from tqdm import tqdm

    from camp_mujoco.envs.rendering import TickSampler, rsrp_at, ticks_per_frame

    path = check_output(path, VIDEO_SUFFIXES, "video")
    encoder_kind = resolve_encoder(path, encoder)
    if still is not None:
        still = check_output(still, (".png",), "still image")
    width, height = (int(v) for v in size)
    check_video_size(width, height)
    frames_out = VideoFrames(env, width, height, camera=camera)
    u = frames_out.env
    params = u.robot_params
    if frames_per_decision is not None:
        if fps is not None:
            raise RecordingError("give fps or the deprecated frames_per_decision, not both")
        if isinstance(frames_per_decision, bool) or not isinstance(frames_per_decision, int) \
                or frames_per_decision < 1:
            raise RecordingError(f"frames_per_decision must be an int >= 1, got "
                                 f"{frames_per_decision!r}")
        warnings.warn("frames_per_decision is deprecated; use fps (frames per simulated "
                      "second)", DeprecationWarning, stacklevel=2)
        fps = frames_per_decision / float(params.decision_duration_s)
    fps = _check_rate("fps", DEFAULT_FPS if fps is None else fps,
                      "frames per simulated second")
    speed = _check_rate("speed", speed, "playback speed-up")
    try:
        every = ticks_per_frame(fps, params.control_rate_hz)
    except ValueError as e:
        raise RecordingError(str(e)) from None
    playback = fps * speed
    _check_playback(playback)

    began = time.perf_counter()
    sampler = TickSampler([(camera, frames_out.camera_w, height)])
    steps = iter_rollout(env, policy, seed=seed, start=start, max_decisions=max_decisions)
    n_frames, decisions, last, name = 0, 0, None, encoder_kind
    with atomic_path(path) as tmp:
        writer = open_video_writer(tmp, playback, (width, height), encoder_kind)
        name = writer.name
        try:
            first = next(steps)  # the env is reset: hook its (possibly rebuilt) backend
            sampler.attach(u.backend, every)
            info = first.info
            state = {"decision": 0, "cell": info["serving_cell_name"],
                     "handovers": info["handover_count"], "reward": 0.0, "return": 0.0}
            frames_out.trail.append(first.positions)
            tick0 = u.backend.ticks
            bar = tqdm(total=max_decisions, unit="decision", desc=f"video {path.name}",
                       disable=None if progress is None else not progress, leave=False)
            for step in steps:
                decisions += 1
                info = step.info
                # frames after the env's end of the decision (the goal cut it) are dropped
                ticks = [s for s in sampler.take() if s.time_s <= step.time_s + _TIME_EPS_S]
                rsrp = rsrp_at([s.time_s for s in ticks], info)
                for i, (s, r) in enumerate(zip(ticks, rsrp)):
                    k = s.tick - tick0 - 1
                    if i == len(ticks) - 1:  # the decision's last frame: its end state
                        state = {"decision": step.index, "cell": info["serving_cell_name"],
                                 "handovers": info["handover_count"], "reward": step.reward,
                                 "return": step.return_}
                    hud = _hud(s.time_s, float(r), dict(state, decision=step.index))
                    last = frames_out.frame(s.images[0], step.positions[:k + 1], s.pose, hud)
                    writer.write(last)
                    n_frames += 1
                frames_out.trail.append(step.positions)
                tick0 = u.backend.ticks
                bar.update(1)
            bar.close()
        finally:
            sampler.detach()
            writer.close()
    if still is not None and last is not None:
        from camp_mujoco.files.atomic import atomic_write_bytes

        ok, png = cv2.imencode(".png", cv2.cvtColor(last, cv2.COLOR_RGB2BGR))
        atomic_write_bytes(still, png.tobytes())
    return {"path": str(path), "frames": n_frames, "fps": fps, "speed": speed,
            "playback_fps": playback, "size": (width, height), "camera": camera,
            "encoder": name, "decisions": decisions, "bytes": path.stat().st_size,
            "seconds": time.perf_counter() - began,
            "sim_time_s": float(u._episode["time_s"])}
