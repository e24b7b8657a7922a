"""Frames of a CampNav environment: the top-down map view with trail and HUD, the MuJoCo
cameras, or both side by side. All frames are RGB uint8 of the env's render size.

Frames inside a decision (`ContinuousFrames`, and ``camp video`` through `TickSampler`):
a decision lasts 3 s of simulated time and ``env.render()`` shows only its end. To see the
motion, frames are taken at a fixed simulated-time rate ``fps`` = ``control_rate_hz / k``
(every ``k`` control ticks, counted from the reset, so the rate holds across decisions):
the MuJoCo backend calls a `TickSampler` at those ticks while its physics state is live
(`camp_mujoco.sim.base.Backend.set_tick_hook`), which renders the cameras there; the map
panel draws the robot at the same tick's pose. The kinematic env moves its robot with the
task model (no backend step), so its frames come from the decision's per-tick positions
(headings by `reconstruct_yaws`). Frame ``n`` shows the state at ``n / fps`` seconds
after the reset, ``n = 1 .. floor(T * fps)`` for an episode of ``T`` simulated seconds (a
decision cut short at the goal or by a collision keeps the frames up to its end).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import gymnasium as gym
import numpy as np

from camp_mujoco.robot.tracker import wrap_angle
from camp_mujoco.viz.map_view import MapCanvas

__all__ = ["render_frame", "map_frame", "draw_hud", "fit", "hud_lines", "ticks_per_frame",
           "reconstruct_yaws", "rsrp_at", "TickSample", "TickSampler", "ContinuousFrames"]

_FONT = cv2.FONT_HERSHEY_SIMPLEX
_TRAIL = (255, 255, 255)
_MOVING_M_PER_TICK = 1e-3  # below this per-tick displacement the robot counts as turning
_TIME_EPS_S = 1e-6  # tick times are multiples of 20 ms; this absorbs float sums only


def fit(image: np.ndarray, width: int, height: int, fill: int = 30) -> np.ndarray:
    """Scale ``image`` to fit (width, height) keeping its aspect, letterboxed."""
    h, w = image.shape[:2]
    scale = min(width / w, height / h)
    new = (max(1, int(w * scale)), max(1, int(h * scale)))
    resized = cv2.resize(image, new, interpolation=cv2.INTER_AREA if scale < 1 else
                         cv2.INTER_NEAREST)
    out = np.full((height, width, 3), fill, np.uint8)
    y0, x0 = (height - new[1]) // 2, (width - new[0]) // 2
    out[y0:y0 + new[1], x0:x0 + new[0]] = resized
    return out


def draw_hud(image: np.ndarray, lines: list[str]) -> np.ndarray:
    """Write ``lines`` in the top-left corner on a translucent dark box, in place."""
    if not lines:
        return image
    scale, pad, step = 0.45, 6, 16
    width = max(cv2.getTextSize(t, _FONT, scale, 1)[0][0] for t in lines) + 2 * pad
    height = step * len(lines) + pad
    box = image[:height, :width].astype(np.float32)
    image[:height, :width] = (0.35 * box).astype(np.uint8)
    for i, text in enumerate(lines):
        cv2.putText(image, text, (pad, pad + 10 + i * step), _FONT, scale, (255, 255, 255), 1,
                    cv2.LINE_AA)
    return image


def _hud(t: float, decisions: int, rsrp: float, cell: str, handovers: int,
         return_: float) -> list[str]:
    return [f"t {t:6.1f} s   decisions {decisions}",
            f"RSRP {rsrp:7.1f} dBm   cell {cell}",
            f"handovers {handovers}   return {return_:8.2f}"]


def hud_lines(env) -> list[str]:
    """Time, RSRP, serving cell, handovers and return of the running episode."""
    ep = env._episode
    serving = env.serving_cell
    return _hud(ep["time_s"], len(ep["actions"]), float(ep["rsrp"][serving]),
                env.radio_map.cell_names[serving], ep["handover_count"], ep["return"])


def _canvas(env, width: int, height: int) -> MapCanvas:
    if env._canvas is None:
        layout = env.layout
        px_per_m = min(width / layout.width, height / layout.depth)
        env._canvas = MapCanvas(layout, env.radio_map, env.scenario.base_stations,
                                px_per_m=max(px_per_m, 4.0))
    return env._canvas


def map_frame(env, width: int, height: int, *, trail: np.ndarray | None = None,
              pose=None, hud: list[str] | None = None) -> np.ndarray:
    """The OpenCV top-down view: heatmap, racks, goal, trail, robot, HUD. By default the
    episode's trail, the current pose and `hud_lines`; a frame inside a decision passes
    its ``trail`` (n, 2) [m], ``pose`` (x [m], y [m], yaw [rad]) and ``hud`` lines."""
    canvas = _canvas(env, width, height)
    image = canvas.base.copy()
    if trail is None:
        trail = np.concatenate(env._episode["trail"])
    canvas.draw_path(image, trail, _TRAIL, 2)
    x, y, yaw = env.pose if pose is None else pose
    canvas.draw_robot(image, float(x), float(y), float(yaw), (0, 0, 0))
    image = fit(image, width, height)
    return draw_hud(image, hud_lines(env) if hud is None else hud)


def _cameras(view: str, width: int, height: int) -> tuple[tuple[str, int, int], ...]:
    """(camera, width, height) of the MuJoCo images a frame of ``view`` needs."""
    if view in ("follow", "top_down"):
        return ((view, width, height),)
    if view == "follow+map":
        return (("follow", max(16, width // 2), height),)
    return ()


def _compose(env, view: str, width: int, height: int, images, trail, pose, hud) -> np.ndarray:
    if view == "map":
        return map_frame(env, width, height, trail=trail, pose=pose, hud=hud)
    if view in ("follow", "top_down"):
        return draw_hud(np.ascontiguousarray(images[0]), hud_lines(env) if hud is None else hud)
    if view == "follow+map":
        half = max(16, width // 2)
        return np.concatenate([np.ascontiguousarray(images[0]),
                               map_frame(env, width - half, height, trail=trail, pose=pose,
                                         hud=hud)], axis=1)
    raise ValueError(f"unknown render_view {view!r}")


def render_frame(env) -> np.ndarray:
    """The frame for ``env.render_view`` at ``env.render_size``."""
    width, height = env.render_size
    view = env.render_view
    images = [env.backend.render(c, width=w, height=h) for c, w, h in _cameras(view, width,
                                                                                height)]
    return _compose(env, view, width, height, images, None, None, None)


# ---------------------------------------------------------------- frames inside decisions
def ticks_per_frame(fps: float, control_rate_hz: float) -> int:
    """Control ticks ``k`` between frames for ``fps`` frames per simulated second: frames
    sample the control ticks, so ``fps`` must be ``control_rate_hz / k`` for an integer
    ``k >= 1`` (at 50 Hz: 50, 25, 16.67, 12.5, 10, 8.33, ..., 2, ..., 1, 0.5, ...).
    Raises ValueError otherwise, naming the nearest valid rates."""
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)) \
            or not math.isfinite(fps) or fps <= 0:
        raise ValueError(f"fps must be a finite number > 0 [frames per simulated second], "
                         f"got {fps!r}")
    rate = float(control_rate_hz)
    if fps > rate:
        raise ValueError(f"fps {fps:g} is above the control rate: at most {rate:g} frames "
                         f"per simulated second (one per control tick)")
    k = max(1, round(rate / fps))
    if abs(rate / k - fps) > 1e-6 * fps:
        near = sorted({rate / max(1, math.floor(rate / fps)), rate / math.ceil(rate / fps)},
                      reverse=True)
        raise ValueError(f"fps {fps:g}: frames are taken every k control ticks "
                         f"({rate:g} Hz), so fps must be {rate:g} / k; nearest: "
                         + " or ".join(f"{v:.4g}" for v in near))
    return int(k)


def reconstruct_yaws(positions: np.ndarray, start_xy, yaw0: float, yaw1: float) -> np.ndarray:
    """Headings (T,) at the ticks of a decision from its positions (T, 2): exact ``yaw0``
    before and ``yaw1`` at the last tick, the direction of motion where the robot moves,
    shortest-arc interpolation in between."""
    positions = np.asarray(positions, float).reshape(-1, 2)
    n = len(positions)
    prev = np.vstack([np.asarray(start_xy, float).reshape(1, 2), positions[:-1]])
    d = positions - prev
    moving = np.hypot(d[:, 0], d[:, 1]) > _MOVING_M_PER_TICK
    moving[-1] = False
    idx = np.concatenate(([-1.0], np.flatnonzero(moving).astype(float), [n - 1.0]))
    vals = np.concatenate(([yaw0], np.arctan2(d[moving, 1], d[moving, 0]), [yaw1]))
    vals = np.unwrap(vals)
    return wrap_angle(np.interp(np.arange(n, dtype=float), idx, vals))


def rsrp_at(times, info: dict) -> np.ndarray:
    """Serving RSRP [dBm] at simulated times ``times`` [s] inside the decision ``info``
    reports: the value of the env's 40 ms radio sample that covers each time
    (``info["path_serving_rsrp_dbm"]``, ``info["path_dt_s"]``, ending at
    ``info["time_s"]``)."""
    dt = np.asarray(info["path_dt_s"], float)
    rsrp = np.asarray(info["path_serving_rsrp_dbm"], float)
    n = int(info.get("path_samples", len(dt)))
    ends = float(info["time_s"]) - dt[:n].sum() + np.cumsum(dt[:n])
    i = np.searchsorted(ends, np.asarray(times, float) - _TIME_EPS_S)
    return rsrp[np.minimum(i, n - 1)]


class TickSample(NamedTuple):
    """One frame tick: ``tick`` (control ticks since the reset), ``time_s`` [s],
    ``pose`` (x [m], y [m], yaw [rad]) and the camera ``images`` (RGB uint8, one per
    requested camera; empty for the map view)."""

    tick: int
    time_s: float
    pose: tuple[float, float, float]
    images: tuple[np.ndarray, ...]


class TickSampler:
    """The tick hook (`Backend.set_tick_hook`) of the frame recorders: at every frame tick
    it renders ``cameras`` ((name, width [px], height [px]), ...) from the backend's live
    state and keeps a `TickSample`; `take` hands them over. Rendering reads the physics
    state only (the trajectory is the same bit for bit, tested)."""

    def __init__(self, cameras=()):
        self.cameras = tuple((str(c), int(w), int(h)) for c, w, h in cameras)
        self.backend = None
        self._samples: list[TickSample] = []

    def attach(self, backend, every: int) -> None:
        """Hook onto ``backend`` (detaching from a previous one), a frame every ``every``
        control ticks; pending samples are dropped."""
        if self.backend is not None and self.backend is not backend:
            self.backend.set_tick_hook(None)
        backend.set_tick_hook(self, every)
        self.backend = backend
        self._samples = []

    def detach(self) -> None:
        """Remove the hook (idempotent)."""
        if self.backend is not None:
            self.backend.set_tick_hook(None)
            self.backend = None

    def __call__(self, tick: int, time_s: float, pose) -> None:
        render = self.backend.render
        images = tuple(render(c, width=w, height=h) for c, w, h in self.cameras)
        self._samples.append(TickSample(tick, time_s, pose, images))

    def take(self) -> list[TickSample]:
        """The samples since the last call (and forget them)."""
        out, self._samples = self._samples, []
        return out


class ContinuousFrames(gym.Wrapper):
    """Frames inside every decision, at a fixed simulated-time rate, as Gymnasium's
    ``"rgb_array_list"`` render mode.

    ``render()`` returns the list of frames since its previous call: after ``reset`` the
    start frame (the env's own ``render()``), after each ``step`` the decision's frames at
    simulated times ``n / fps`` (``fps x 3`` per full decision; a decision cut short has
    fewer), each of ``render_view`` at ``render_size`` with the HUD at that time. On the
    MuJoCo env the cameras are rendered from the live physics state at those ticks; on
    the kinematic env the map view draws the per-tick positions. ``metadata["render_fps"]``
    is ``fps * speed``, so a list of frames plays at ``speed`` times simulated time, e.g.
    ``gymnasium.utils.save_video.save_video(frames, folder, fps=env.metadata["render_fps"])``
    or `camp_mujoco.recording.video.write_frames`.

    Gymnasium's ``RecordVideo`` takes one frame per ``step`` (it keeps only the last of a
    list), so on a plain ``render_mode="rgb_array"`` env it records decision ends at the
    env's ``render_fps`` (a 12x time-lapse, 4 fps); use this wrapper for the frames in
    between.

    Args:
        env: a CampNav env (either backend) made with ``render_mode="rgb_array"``.
        fps: frames per simulated second, ``control_rate_hz / k`` (default 10: every 5th
            50 Hz tick); see `ticks_per_frame`.
        speed: playback speed-up > 0 (1: real time; 4: a 4x time-lapse).

    The frames are held until ``render()`` is called (about 0.9 MB each at 640 x 480);
    call it after every step or episode.
    """

    def __init__(self, env: gym.Env, fps: float = 10.0, speed: float = 1.0):
        super().__init__(env)
        u = env.unwrapped
        if env.render_mode != "rgb_array":
            raise ValueError(f"ContinuousFrames needs an env made with render_mode='rgb_array', "
                             f"got {env.render_mode!r}")
        speed_ok = (not isinstance(speed, bool) and isinstance(speed, (int, float))
                    and math.isfinite(speed) and speed > 0)
        if not speed_ok:
            raise ValueError(f"speed must be a finite number > 0 (playback speed-up), "
                             f"got {speed!r}")
        self.every = ticks_per_frame(fps, u.robot_params.control_rate_hz)
        self.fps, self.speed = float(fps), float(speed)
        self.metadata = dict(env.metadata, render_modes=["rgb_array_list"],
                             render_fps=self.fps * self.speed)
        width, height = u.render_size
        self._sampler = TickSampler(_cameras(u.render_view, width, height))
        self._live = u.backend_name == "mujoco"  # the env steps its backend: hook it
        self._frames: list[np.ndarray] = []
        self._trail: list[np.ndarray] = []
        self._ticks = 0
        self._info: dict | None = None

    @property
    def render_mode(self) -> str:
        return "rgb_array_list"

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        u = self.env.unwrapped
        if self._live:
            self._sampler.attach(u.backend, self.every)  # a rebuilt backend after close()
        self._frames = [render_frame(u)]
        self._trail = [np.array([info["pose"][:2]], float)]
        self._ticks, self._info = 0, info
        return obs, info

    def step(self, action):
        if self._info is None:
            raise RuntimeError("call reset() before step()")
        u = self.env.unwrapped
        before = self._info
        obs, reward, terminated, truncated, info = self.env.step(action)
        positions = np.asarray(u._episode["trail"][-1], float).reshape(-1, 2)
        dt = 1.0 / float(u.robot_params.control_rate_hz)
        t_end = float(info["time_s"])
        if self._live:
            ticks = [s for s in self._sampler.take() if s.time_s <= t_end + _TIME_EPS_S]
        else:  # the task model moved the robot: its per-tick positions
            yaws = reconstruct_yaws(positions, before["pose"][:2], before["pose"][2],
                                    info["pose"][2])
            t0 = float(before["time_s"])
            ticks = []
            for k in range((-self._ticks - 1) % self.every, len(positions), self.every):
                t = t_end if k == len(positions) - 1 else t0 + dt * (k + 1)
                ticks.append(TickSample(self._ticks + k + 1, t,
                                        (*positions[k], float(yaws[k])), ()))
        width, height = u.render_size
        rsrp = rsrp_at([s.time_s for s in ticks], info)
        # inside the decision the HUD shows the previous decision's end state, with the
        # time and serving RSRP of the frame; the decision's end frame the env's own HUD
        done = len(u._episode["actions"]) - 1
        cell, handovers = str(before["serving_cell_name"]), int(before["handover_count"])
        return_before = float(u._episode["return"]) - float(reward)
        for s, r in zip(ticks, rsrp):
            k = s.tick - self._ticks - 1
            trail = np.concatenate(self._trail + [positions[:k + 1]])
            hud = (hud_lines(u) if k >= len(positions) - 1 else
                   _hud(s.time_s, done, float(r), cell, handovers, return_before))
            self._frames.append(_compose(u, u.render_view, width, height, s.images, trail,
                                         s.pose, hud))
        self._trail.append(positions)
        self._ticks = u.backend.ticks if self._live else self._ticks + len(positions)
        self._info = info
        return obs, reward, terminated, truncated, info

    def render(self) -> list[np.ndarray]:
        """The frames since the previous call (RGB uint8 arrays of ``render_size``)."""
        out, self._frames = self._frames, []
        return out

    def close(self):
        self._sampler.detach()
        self._frames = []
        super().close()
