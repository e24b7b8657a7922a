"""Generate the MuJoCo warehouse scene for a scenario.

`build_scene` returns ``(xml, assets)`` for ``mujoco.MjModel.from_xml_string(xml, assets)``:
the Husky from ``models/husky/robot.xml`` (included through the assets dict, so nothing is
written to disk), a floor plane covering the hall and textured with the radio heatmap
(``camp_mujoco.viz.heatmap.radio_floor_image`` when a radio map is given, else a flat
colour), the four outer walls and every interior wall / shelf as static boxes, and a marker
(mast + antenna) per base station. The XML is built with ``xml.etree.ElementTree``, so
names from scenario files are escaped; geoms of obstacles are named ``<kind>_<i>[_name]``.

Geom groups: group 0 holds exactly the walls and shelves (the ``obstacles`` body), which is
what the lidar's rays see (`camp_mujoco.sim.lidar`); the floor and the base-station markers
are in group 1, the robot's visual geoms in group 2 and its collision geoms in group 3. All of
0-2 are rendered.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from camp_mujoco.resources import models_dir
from camp_mujoco.world.layout import Layout

__all__ = ["build_scene", "robot_xml_path", "floor_texture_png"]


_SHELF_RGBA = "0.55 0.35 0.2 1"
_WALL_RGBA = "0.7 0.7 0.72 1"
_FLOOR_RGB = (150, 150, 150)


def robot_xml_path() -> Path:
    """Path of the standalone Husky MJCF."""
    return models_dir() / "husky" / "robot.xml"


def _fmt(*vals: float) -> str:
    return " ".join(f"{v:.6g}" for v in vals)


def floor_texture_png(image: np.ndarray | None) -> bytes:
    """Encode an (H, W, 3) uint8 RGB image (row 0 = north edge) as PNG bytes for MuJoCo;
    None gives a flat grey 8 x 8 texture."""
    import cv2

    if image is None:
        image = np.empty((8, 8, 3), np.uint8)
        image[:] = _FLOOR_RGB
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"floor image must be (H, W, 3) uint8, got {image.shape} {image.dtype}")
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(image[:, :, ::-1]))
    if not ok:  # pragma: no cover
        raise RuntimeError("PNG encoding of the floor texture failed")
    return buf.tobytes()


def build_scene(layout: Layout, base_stations: Sequence = (), radio_map=None, *,
                floor_image: np.ndarray | None = None, shadows: bool = False, msaa: int = 0,
                offscreen_size: tuple[int, int] = (1280, 960),
                robot_xml: Path | None = None) -> tuple[str, dict[str, bytes]]:
    """MJCF text and assets of the warehouse scene.

    Args:
        layout: hall, walls and shelves.
        base_stations: objects with ``name, x, y, height`` (markers only).
        radio_map: a RadioMap; its ``radio_floor_image`` becomes the floor texture.
        floor_image: an explicit (H, W, 3) uint8 RGB floor image (row 0 = north), overrides
            ``radio_map``.
        shadows: let the light cast shadows (slow on CPU rendering).
        msaa: off-screen multisample count (0 = off).
        offscreen_size: maximum off-screen render size (width, height) [px].
        robot_xml: robot MJCF to include (default ``models/husky/robot.xml``).
    """
    if floor_image is None and radio_map is not None:
        from camp_mujoco.viz.heatmap import radio_floor_image

        floor_image = radio_floor_image(radio_map)
    robot_path = robot_xml_path() if robot_xml is None else Path(robot_xml)
    W, D = float(layout.width), float(layout.depth)

    root = ET.Element("mujoco", model="warehouse")
    ET.SubElement(root, "include", file="robot.xml")
    ET.SubElement(root, "statistic", center=_fmt(W / 2, D / 2, 0.5), extent=_fmt(max(W, D)))
    vis = ET.SubElement(root, "visual")
    ET.SubElement(vis, "headlight", diffuse="0.6 0.6 0.6", ambient="0.35 0.35 0.35",
                  specular="0 0 0")
    ET.SubElement(vis, "global", offwidth=str(int(offscreen_size[0])),
                  offheight=str(int(offscreen_size[1])), azimuth="120", elevation="-30")
    ET.SubElement(vis, "quality", offsamples=str(int(msaa)),
                  shadowsize="4096" if shadows else "0")
    ET.SubElement(vis, "map", znear="0.01", zfar="200")

    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", type="skybox", builtin="gradient", rgb1="0.3 0.5 0.7",
                  rgb2="0 0 0", width="64", height="384")
    ET.SubElement(asset, "texture", name="radio_floor", type="2d", file="radio_floor.png")
    ET.SubElement(asset, "material", name="radio_floor", texture="radio_floor",
                  texrepeat="1 1", texuniform="false", reflectance="0")
    ET.SubElement(asset, "material", name="shelf", rgba=_SHELF_RGBA)
    ET.SubElement(asset, "material", name="wall", rgba=_WALL_RGBA)
    ET.SubElement(asset, "material", name="base_station", rgba="0.1 0.3 0.9 1")

    wb = ET.SubElement(root, "worldbody")
    ET.SubElement(wb, "light", name="sun", pos=_fmt(W / 2, D / 2, 12), dir="0 0 -1",
                  directional="true", castshadow="true" if shadows else "false",
                  diffuse="0.6 0.6 0.6")
    # Planes collide as infinite planes; size only sets the drawn (and textured) extent.
    ET.SubElement(wb, "geom", name="floor", type="plane", pos=_fmt(W / 2, D / 2, 0),
                  size=_fmt(W / 2, D / 2, 0.05), material="radio_floor", condim="3",
                  friction="1 0.005 0.0001", group="1")
    # All walls and shelves live in one static body, so a single contact sensor
    # (``obstacle_contact``) reports whether any robot geom touches any of them.
    obst = ET.SubElement(wb, "body", name="obstacles")
    t, h = 0.2, float(layout.wall_height)
    for name, cx, cy, sx, sy in (
        ("outer_wall_south", W / 2, -t / 2, W / 2 + t, t / 2),
        ("outer_wall_north", W / 2, D + t / 2, W / 2 + t, t / 2),
        ("outer_wall_west", -t / 2, D / 2, t / 2, D / 2),
        ("outer_wall_east", W + t / 2, D / 2, t / 2, D / 2),
    ):
        ET.SubElement(obst, "geom", name=name, type="box", pos=_fmt(cx, cy, h / 2),
                      size=_fmt(sx, sy, h / 2), material="wall", rgba="0.7 0.7 0.72 0.25")
    for i, b in enumerate(layout.obstacles):
        kind = "wall" if b.kind == "wall" else "shelf"
        name = f"{kind}_{i}" + (f"_{b.name}" if b.name else "")
        ET.SubElement(obst, "geom", name=name, type="box",
                      pos=_fmt((b.xmin + b.xmax) / 2, (b.ymin + b.ymax) / 2, b.height / 2),
                      size=_fmt((b.xmax - b.xmin) / 2, (b.ymax - b.ymin) / 2, b.height / 2),
                      material=kind)
    for i, bs in enumerate(base_stations):
        hgt = float(bs.height)
        body = ET.SubElement(wb, "body", name=f"base_station_{i}_{bs.name}",
                             pos=_fmt(float(bs.x), float(bs.y), 0))
        ET.SubElement(body, "geom", type="cylinder", size=_fmt(0.05, hgt / 2),
                      pos=_fmt(0, 0, hgt / 2), contype="0", conaffinity="0", group="1",
                      material="base_station")
        ET.SubElement(body, "geom", type="sphere", size="0.25", pos=_fmt(0, 0, hgt),
                      contype="0", conaffinity="0", group="1", rgba="1 0.2 0.1 1")
        ET.SubElement(body, "site", name=f"base_station_{i}_{bs.name}_antenna",
                      pos=_fmt(0, 0, hgt), size="0.05")
    fovy = 50.0
    zc = 0.5 * max(D, W * 480 / 640) / np.tan(np.radians(fovy / 2)) * 1.08
    ET.SubElement(wb, "camera", name="overview", pos=_fmt(W / 2, D / 2, zc),
                  xyaxes="1 0 0 0 1 0", fovy=_fmt(fovy))

    sensor = ET.SubElement(root, "sensor")
    ET.SubElement(sensor, "contact", name="obstacle_contact", subtree1="chassis",
                  body2="obstacles", num="1", data="found")

    ET.indent(root, space="  ")
    xml = ET.tostring(root, encoding="unicode")
    assets = {"robot.xml": robot_path.read_bytes(), "radio_floor.png": floor_texture_png(floor_image)}
    return xml, assets
