"""Frames of a CampNav environment: the top-down map view with trail and HUD, the MuJoCo
cameras, or both side by side. All frames are RGB uint8 of the env's render size."""

from __future__ import annotations

import cv2
import numpy as np

from camp_mujoco.viz.map_view import MapCanvas

__all__ = ["render_frame", "map_frame", "draw_hud", "fit"]

_FONT = cv2.FONT_HERSHEY_SIMPLEX
_TRAIL = (255, 255, 255)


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


def hud_lines(env) -> list[str]:
    """Time, RSRP, serving cell, handovers and return of the running episode."""
    ep = env._episode
    serving = env.serving_cell
    return [
        f"t {ep['time_s']:6.1f} s   decisions {len(ep['actions'])}",
        f"RSRP {float(ep['rsrp'][serving]):7.1f} dBm   cell {env.radio_map.cell_names[serving]}",
        f"handovers {ep['handover_count']}   return {ep['return']:8.2f}",
    ]


def map_frame(env, width: int, height: int) -> np.ndarray:
    """The OpenCV top-down view: heatmap, racks, goal, trail, robot, HUD."""
    if env._canvas is None:
        layout = env.layout
        px_per_m = min(width / layout.width, height / layout.depth)
        env._canvas = MapCanvas(layout, env.radio_map, env.scenario.base_stations,
                                px_per_m=max(px_per_m, 4.0))
    canvas = env._canvas
    image = canvas.base.copy()
    canvas.draw_path(image, np.concatenate(env._episode["trail"]), _TRAIL, 2)
    x, y, yaw = env.pose
    canvas.draw_robot(image, x, y, yaw, (0, 0, 0))
    image = fit(image, width, height)
    return draw_hud(image, hud_lines(env))


def render_frame(env) -> np.ndarray:
    """The frame for ``env.render_view`` at ``env.render_size``."""
    width, height = env.render_size
    view = env.render_view
    if view == "map":
        return map_frame(env, width, height)
    if view in ("follow", "top_down"):
        frame = np.ascontiguousarray(env.backend.render(view, width=width, height=height))
        return draw_hud(frame, hud_lines(env))
    if view == "follow+map":
        half = max(16, width // 2)
        camera = np.ascontiguousarray(env.backend.render("follow", width=half, height=height))
        return np.concatenate([camera, map_frame(env, width - half, height)], axis=1)
    raise ValueError(f"unknown render_view {view!r}")
