"""Top-down map view of a scenario, drawn with OpenCV.

`MapCanvas` owns the world-to-pixel transform (metres to pixels, y up) and draws the static
scene once: RSRP heatmap, hatched handover regions, shelves, start region, goal and base
stations. Dynamic layers (a robot, its trail, a HUD) are drawn on copies by the caller.
"""

from __future__ import annotations

import cv2
import numpy as np

from camp_mujoco.viz.heatmap import RSRP_RANGE_DBM, colorize, radio_floor_image

__all__ = ["MapCanvas", "render_scenario_png"]

_SHELF = (70, 70, 70)
_SHELF_EDGE = (20, 20, 20)
_GOAL = (255, 255, 255)
_START = (255, 255, 255)
_STATION = (255, 0, 255)
_FONT = cv2.FONT_HERSHEY_SIMPLEX


class MapCanvas:
    """A top-down picture of ``layout`` (+ optional radio map) at ``px_per_m`` pixels/metre.

    Args:
        layout: the `Layout`.
        radio_map: optional `RadioMap` whose serving RSRP becomes the background.
        base_stations: optional cells drawn as labelled markers.
        px_per_m: scale [pixel / m]; the image is (depth * s, width * s).
    """

    def __init__(self, layout, radio_map=None, base_stations=(), px_per_m: float = 15.0):
        self.layout = layout
        self.scale = float(px_per_m)
        self.height = int(round(layout.depth * self.scale))
        self.width = int(round(layout.width * self.scale))
        self.base = self._draw_static(radio_map, base_stations)

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) [m] to integer pixel coordinates (..., 2) (col, row)."""
        xy = np.asarray(xy, dtype=float)
        col = xy[..., 0] * self.scale
        row = (self.layout.depth - xy[..., 1]) * self.scale
        return np.stack([col, row], axis=-1).round().astype(np.int32)

    def _draw_static(self, radio_map, base_stations) -> np.ndarray:
        size = (self.width, self.height)
        if radio_map is not None:
            ppc = max(1, int(round(self.scale * self.layout.resolution)))
            floor = radio_floor_image(radio_map, pixels_per_cell=ppc)
            img = cv2.resize(floor, size, interpolation=cv2.INTER_NEAREST)
        else:
            img = np.full((self.height, self.width, 3), 235, np.uint8)
        for box in self.layout.obstacles:
            p0 = self.to_px([box.xmin, box.ymax])
            p1 = self.to_px([box.xmax, box.ymin])
            cv2.rectangle(img, tuple(map(int, p0)), tuple(map(int, p1)), _SHELF, -1)
            cv2.rectangle(img, tuple(map(int, p0)), tuple(map(int, p1)), _SHELF_EDGE, 1)
        r = self.layout.start_region
        cv2.rectangle(img, tuple(map(int, self.to_px([r.xmin, r.ymax]))),
                      tuple(map(int, self.to_px([r.xmax, r.ymin]))), _START, 1, cv2.LINE_AA)
        g = self.layout.goal
        center = tuple(map(int, self.to_px([g.x, g.y])))
        cv2.circle(img, center, max(3, int(g.tolerance * self.scale)), _GOAL, 2, cv2.LINE_AA)
        cv2.drawMarker(img, center, _GOAL, cv2.MARKER_CROSS, 10, 2)
        for station in base_stations:
            c = tuple(map(int, self.to_px([station.x, station.y])))
            cv2.drawMarker(img, c, _STATION, cv2.MARKER_TRIANGLE_UP, 16, 2, cv2.LINE_AA)
            cv2.putText(img, station.name, (c[0] + 8, c[1] - 6), _FONT, 0.4, _STATION, 1,
                        cv2.LINE_AA)
        return img

    def draw_robot(self, image: np.ndarray, x: float, y: float, yaw: float,
                   color: tuple[int, int, int] = (255, 255, 255)) -> None:
        """Draw the robot disc and a heading tick, in place."""
        c = self.to_px([x, y])
        r = max(2, int(self.layout.robot_radius * self.scale))
        cv2.circle(image, tuple(map(int, c)), r, color, 2, cv2.LINE_AA)
        tip = self.to_px([x + np.cos(yaw) * self.layout.robot_radius,
                          y + np.sin(yaw) * self.layout.robot_radius])
        cv2.line(image, tuple(map(int, c)), tuple(map(int, tip)), color, 2, cv2.LINE_AA)

    def draw_path(self, image: np.ndarray, xy: np.ndarray,
                  color: tuple[int, int, int] = (255, 255, 255), thickness: int = 2) -> None:
        """Draw a polyline through world points (N, 2), in place."""
        if len(xy) >= 2:
            cv2.polylines(image, [self.to_px(xy).reshape(-1, 1, 2)], False, color, thickness,
                          cv2.LINE_AA)


def _colorbar(height: int, vmin: float, vmax: float, width: int = 18) -> np.ndarray:
    """A vertical colour bar (top = vmax) with dBm tick labels, (height, width + 70, 3)."""
    ramp = np.linspace(vmax, vmin, height)[:, None].repeat(width, axis=1)
    bar = colorize(ramp, vmin, vmax)
    panel = np.full((height, width + 70, 3), 255, np.uint8)
    panel[:, :width] = bar
    for value in np.arange(np.ceil(vmin / 10) * 10, vmax + 1e-9, 10):
        row = int(round((vmax - value) / (vmax - vmin) * (height - 1)))
        cv2.line(panel, (width, row), (width + 5, row), (0, 0, 0), 1)
        cv2.putText(panel, f"{value:.0f}", (width + 8, min(height - 3, max(10, row + 4))),
                    _FONT, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return panel


def render_scenario_png(scenario, path, px_per_m: float | None = None) -> np.ndarray:
    """Write the scenario's picture (heatmap, hatched handover regions, shelves, cells,
    start region, goal, colour bar in dBm, title) to ``path``; returns the RGB image."""
    layout = scenario.layout
    scale = px_per_m or 800.0 / max(layout.width, layout.depth)
    canvas = MapCanvas(layout, scenario.radio_map, scenario.base_stations, px_per_m=scale)
    body = canvas.base
    bar = _colorbar(body.shape[0], *RSRP_RANGE_DBM)
    gap = np.full((body.shape[0], 10, 3), 255, np.uint8)
    image = np.concatenate([body, gap, bar], axis=1)
    title = np.full((48, image.shape[1], 3), 255, np.uint8)
    cv2.putText(title, f"{scenario.name}: serving-cell RSRP [dBm per RE]", (6, 18), _FONT, 0.55,
                (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(title, "hatched: handover region (A3 band); triangles: gNBs; square: start; "
                "circle: goal", (6, 38), _FONT, 0.42, (60, 60, 60), 1, cv2.LINE_AA)
    image = np.concatenate([title, image], axis=0)
    from camp_mujoco.files.atomic import atomic_write_bytes

    ok, encoded = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if not ok:  # pragma: no cover - OpenCV always encodes PNG
        raise RuntimeError("PNG encoding failed")
    atomic_write_bytes(path, encoded.tobytes())
    return image
