"""Every shipped scenario: 10 s of random decisions, no warning, no NaN, no wall passage."""

import math
import zlib

import numpy as np
import pytest

from camp_mujoco.robot.params import RobotParams
from camp_mujoco.sim import make_backend

P = RobotParams()


def _names():
    from camp_mujoco.scenario import list_scenarios

    return list_scenarios()


@pytest.fixture(scope="module")
def scenarios():
    from camp_mujoco.scenario import load_scenario

    return {n: load_scenario(n) for n in _names()}


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.parametrize("name", _names())
def test_random_decisions_on_every_scenario(scenarios, name, backend):
    sc = scenarios[name]
    lay = sc.layout
    rng = np.random.default_rng(zlib.crc32(name.encode()))  # hash() is salted per process
    with make_backend(backend, lay, base_stations=sc.base_stations) as b:
        x, y = lay.sample_free(rng, 1)[0]
        b.reset(x, y, rng.uniform(-math.pi, math.pi))
        paths, rates, speeds = [], [], []
        for _ in range(10):  # 10 decisions = 10 s
            r = b.step_decision(float(rng.integers(0, 8) * math.pi / 4), 1.0)
            assert np.isfinite(r.positions).all() and np.isfinite(r.pose).all()
            paths.append(r.positions)
            rates.append(np.abs(r.yaw_rates).max())
            speeds.append(np.abs(r.speeds).max())
        if backend == "mujoco":
            assert b.warnings() == {}
    # kinematic: exactly within the limits; MuJoCo: speed within 1 %, yaw rate peaks
    # transiently ~15 % above the reference limit from stick-slip in the skid (README)
    slack = (1e-9, 1e-9) if backend == "kinematic" else (0.01, 0.2)
    assert max(speeds) <= P.max_speed * (1 + slack[0])
    assert max(rates) <= P.max_yaw_rate * (1 + slack[1])
    path = np.concatenate(paths)
    # never through a wall or shelf: the centre keeps at least the half-width of the
    # chassis (0.335 m) from every obstacle, less 3 cm of contact penetration
    assert lay.clearance(path).min() > P.width / 2 - 0.03
