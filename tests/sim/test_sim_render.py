"""Scene generation and off-screen rendering."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from camp_mujoco.sim import make_backend
from camp_mujoco.sim.scene import build_scene
from camp_mujoco.world.layout import Box, Goal, Layout, Rect


@pytest.fixture(scope="module")
def layout():
    return Layout(width=20, depth=15, resolution=0.1,
                  obstacles=(Box(10, 4, 11, 11, height=3, name='rack "A" <&>'),
                             Box(14, 0, 14.3, 6, height=4, name="w", kind="wall")),
                  start_region=Rect(1, 1, 3, 3), goal=Goal(18, 13, 1.0), robot_radius=0.6)


def test_scene_xml_valid_and_names_escaped(layout):
    xml, assets = build_scene(layout)
    root = ET.fromstring(xml)
    names = [g.get("name") for g in root.iter("geom")]
    assert 'shelf_0_rack "A" <&>' in names and "wall_1_w" in names
    assert "&amp;" in xml and "&lt;" in xml
    assert set(assets) == {"robot.xml", "radio_floor.png"}


def test_floor_texture_is_the_radio_image(layout):
    """West half red, east half blue: the overview render shows them where they belong."""
    img = np.zeros((150, 200, 3), np.uint8)
    img[:, :100] = (255, 0, 0)
    img[:, 100:] = (0, 0, 255)
    img[:20, :] = (0, 255, 0)  # north edge (row 0) green
    with make_backend("mujoco", layout, floor_image=img) as b:
        b.reset(2.0, 2.0, 0.0)
        im = b.render("overview", 320, 240).astype(int)
    h, w, _ = im.shape
    west, east = im[int(h * 0.6), int(w * 0.2)], im[int(h * 0.6), int(w * 0.8)]
    north = im[int(h * 0.1), int(w * 0.5)]
    assert west[0] > 2 * west[2] and east[2] > 2 * east[0]
    assert north[1] > 2 * max(north[0], north[2])


def test_radio_map_texture_and_base_stations():
    from camp_mujoco.scenario import load_scenario
    from camp_mujoco.viz.heatmap import radio_floor_image

    sc = load_scenario("three_cell")
    with make_backend("mujoco", sc.layout, base_stations=sc.base_stations,
                      radio_map=sc.radio_map) as b:
        m = b.model
        assert m.ntex >= 1
        tex = m.texture("radio_floor")
        expect = radio_floor_image(sc.radio_map)
        assert (tex.height[0], tex.width[0]) == expect.shape[:2]
        for i, bs in enumerate(sc.base_stations):
            site = m.site(f"base_station_{i}_{bs.name}_antenna")
            assert site is not None


@pytest.mark.parametrize("camera", ["follow", "top_down", "overview"])
def test_render_cameras(layout, camera):
    with make_backend("mujoco", layout) as b:
        b.reset(3.0, 3.0, 0.5)
        im = b.render(camera, 640, 480)
        assert im.shape == (480, 640, 3) and im.dtype == np.uint8
        assert im.std() > 5  # not a blank frame
        b.step_decision(0.0, 1.0)
        im2 = b.render(camera, 640, 480)
        assert np.abs(im2.astype(int) - im).sum() > 0
        assert len(b._renderers) == 1
    assert b._renderers == {}
    # close() released the renderer only (as Gymnasium's MuJoCo envs do; SB3's env checker
    # steps an env after closing it): rendering again opens a new one, closed again
    assert b.render(camera).shape == (480, 640, 3)
    b.close()
    assert b._renderers == {}


def test_render_rejects_unknown_camera(layout):
    with make_backend("mujoco", layout) as b:
        b.reset(3.0, 3.0, 0.0)
        with pytest.raises(ValueError, match="camera"):
            b.render("side")
