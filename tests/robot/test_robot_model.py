"""Menagerie-style checks of the MJCF: structure, and every scene steps without warnings."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import camp_mujoco  # noqa: F401
import mujoco

from camp_mujoco.resources import data_dir, models_dir
from camp_mujoco.robot.params import RobotParams

HUSKY = models_dir() / "husky"
WHEELS = ["left_front_wheel", "left_rear_wheel", "right_front_wheel", "right_rear_wheel"]


def _scenario_names():
    return sorted(p.stem for p in data_dir().glob("*.toml"))


def _warnings(d) -> dict:
    return {n: int(d.warning[int(w)].number) for n, w in mujoco.mjtWarning.__members__.items()
            if n != "mjNWARNING" and d.warning[int(w)].number}


def _step_random(m, seconds=2.0, seed=0, xy=None):
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    if xy is not None:
        d.qpos[:2] = xy
    rng = np.random.default_rng(seed)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for _ in range(int(seconds / 0.02)):
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d, int(round(0.02 / m.opt.timestep)))
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert not _warnings(d), _warnings(d)
    return d


def test_robot_structure():
    m = mujoco.MjModel.from_xml_path(str(HUSKY / "robot.xml"))
    p = RobotParams()
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.timestep == pytest.approx(p.physics_timestep)
    assert m.nu == 4 and m.nkey == 1 and m.key(0).name == "home"
    total = sum(m.body_mass)
    assert total == pytest.approx(p.mass, rel=1e-3)
    for w in WHEELS:
        j = m.joint(w)
        assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert m.dof_armature[j.dofadr[0]] == pytest.approx(1.0)
        a = m.actuator(w)
        assert a.gainprm[0] > 100  # velocity servo kv
        assert a.forcelimited[0] and 0 < a.forcerange[1] <= 100
        assert a.ctrlrange[1] == pytest.approx(p.max_wheel_speed)
        wheel_body = m.body(w)
        assert np.linalg.norm(wheel_body.pos[:2] - [np.sign(wheel_body.pos[0]) * p.wheelbase / 2,
                                                     np.sign(wheel_body.pos[1]) * p.track / 2]) < 1e-9
    sensors = {m.sensor(i).name: m.sensor(i).type[0] for i in range(m.nsensor)}
    assert sensors["imu_gyro"] == mujoco.mjtSensor.mjSENS_GYRO
    assert sensors["imu_accel"] == mujoco.mjtSensor.mjSENS_ACCELEROMETER
    for w in WHEELS:
        assert sensors[f"{w}_encoder"] == mujoco.mjtSensor.mjSENS_JOINTPOS
    assert m.site("imu") is not None
    for cam in ("follow", "top_down"):
        assert m.camera(cam) is not None
    # visual geoms never collide; collision geoms in group 3
    for i in range(m.ngeom):
        if m.geom_group[i] == 2:
            assert m.geom_contype[i] == 0 and m.geom_conaffinity[i] == 0
        else:
            assert m.geom_group[i] == 3 and m.geom_contype[i] != 0
    # collision box footprint from the public numbers
    box = m.geom("chassis_collision").size
    assert 2 * box[0] == pytest.approx(0.987) and 2 * box[1] == pytest.approx(0.571)


def test_robot_xml_uses_default_classes():
    root = ET.parse(HUSKY / "robot.xml").getroot()
    classes = {d.get("class") for d in root.iter("default")}
    assert {"husky", "visual", "collision", "wheel"} <= classes


@pytest.mark.parametrize("scene", ["robot.xml", "scene.xml"])
def test_standalone_files_step_without_warnings(scene):
    m = mujoco.MjModel.from_xml_path(str(HUSKY / scene))
    _step_random(m)


@pytest.mark.parametrize("name", _scenario_names())
def test_every_scenario_scene_steps_without_warnings(name):
    from camp_mujoco.scenario import load_scenario
    from camp_mujoco.sim.scene import build_scene

    sc = load_scenario(name)
    xml, assets = build_scene(sc.layout, sc.base_stations, sc.radio_map)
    ET.fromstring(xml)  # valid XML
    m = mujoco.MjModel.from_xml_string(xml, assets)
    d = _step_random(m, seconds=1.0, xy=sc.layout.start_region.center)
    # obstacles are static geoms in one body welded to the world
    assert m.body("obstacles").weldid == 0
    assert d.time > 0
    assert len(sc.layout.obstacles) + 4 == int((m.geom_bodyid == m.body("obstacles").id).sum())
