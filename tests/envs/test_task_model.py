"""The vectorised task model: its pieces equal the components they stand in for, bit for
bit, and a batch of N robots equals N single-robot calls."""

import math

import numpy as np
import pytest

from camp_mujoco.envs.task_model import HEADINGS_RAD, TaskModel, TaskState
from camp_mujoco.radio.handover import NOT_HELD
from camp_mujoco.radio.link import serving_link_at_point
from camp_mujoco.scenario import load_scenario
from camp_mujoco.sim import make_backend


@pytest.fixture(scope="module")
def thesis():
    return TaskModel(load_scenario("thesis"))


@pytest.fixture(scope="module")
def three_cell():
    return TaskModel(load_scenario("three_cell"))


def _states(model, rng, n):
    """n states: random free poses, a third near the goal, a third in the handover band,
    random serving cells and running A3 timers."""
    layout, radio_map = model.layout, model.radio_map
    centres = layout.cell_centers().reshape(-1, 2)
    free = centres[~layout.in_collision(centres)]
    goal = layout.goal
    near = free[np.hypot(free[:, 0] - goal.x, free[:, 1] - goal.y) < 3.0]
    band = free[radio_map.handover_region.reshape(-1)[~layout.in_collision(centres)]]
    pick = np.concatenate([free[rng.integers(len(free), size=n - 2 * (n // 3))],
                           near[rng.integers(len(near), size=n // 3)],
                           band[rng.integers(len(band), size=n // 3)]])
    pick = pick + rng.uniform(-0.05, 0.05, pick.shape)
    yaw = rng.uniform(-math.pi, math.pi, n)
    state, _ = model.reset(pick[:, 0], pick[:, 1], yaw)
    timers = np.where(rng.random((n, model.n_cells)) < 0.3,
                      rng.uniform(0, 0.2, (n, model.n_cells)), NOT_HELD)
    return state._replace(time_s=rng.uniform(0, 500, n), timers=timers,
                          serving=rng.integers(model.n_cells, size=n))


def test_link_equals_the_radio_scalar_function(three_cell):
    rng = np.random.default_rng(0)
    rsrp = three_cell.radio_map.rsrp_at(rng.uniform(0, 40, (500, 2)))
    serving = rng.integers(3, size=500)
    sinr, rate = three_cell.link(rsrp, serving)
    for i in range(500):
        s, r = serving_link_at_point(rsrp[i], int(serving[i]), three_cell.noise_dbm,
                                     three_cell.bandwidth_mhz,
                                     three_cell.max_spectral_efficiency)
        assert (sinr[i], rate[i]) == (s, r)


def test_float_power_is_the_pow_of_python_floats():
    """`TaskModel.link` takes 10 ** (RSRP / 10) from ``np.float_power`` (the C library's
    pow, as Python's ``**``), not from numpy's SIMD ``power``: equal over the RSRP range."""
    x = np.random.default_rng(1).uniform(-30.0, 0.0, 200_000)  # RSRP / 10 [dBm / 10]
    got = np.float_power(10.0, x)
    assert got.tolist() == [10.0 ** v for v in x.tolist()]


def test_motion_equals_the_kinematic_backend_bit_for_bit(thesis):
    """Positions, yaw and path length of the batched table equal KinematicBackend's
    (collisions included): the single env's numbers did not move."""
    rng = np.random.default_rng(1)
    state = _states(thesis, rng, 120)
    actions = rng.integers(8, size=120)
    nxt, out = thesis.step(state._replace(time_s=np.zeros(120)), actions, want_paths=True)
    backend = make_backend("kinematic", thesis.layout, params=thesis.robot_params)
    collisions = 0
    for i in range(120):
        backend.place((state.x[i], state.y[i], state.yaw[i]))
        backend.time = 0.0
        res = backend.step_decision(float(HEADINGS_RAD[actions[i]]), thesis.step_length)
        assert res.pose == (nxt.x[i], nxt.y[i], nxt.yaw[i])
        assert res.collided == (out.collided[i] or (out.reached[i] and res.collided))
        if not out.reached[i]:
            np.testing.assert_array_equal(out.paths[i], res.positions)
            assert out.distance_m[i] == res.distance_m
        collisions += res.collided
    assert collisions > 0


@pytest.mark.parametrize("name", ["thesis", "three_cell"])
def test_a_batch_equals_one_robot_at_a_time(name, thesis, three_cell):
    model = thesis if name == "thesis" else three_cell
    rng = np.random.default_rng(2)
    n = 90
    state = _states(model, rng, n)
    seen = {"reached": 0, "collided": 0, "handovers": 0}
    for _ in range(4):
        actions = rng.integers(8, size=n)
        nxt, out = model.step(state, actions)
        for i in range(n):
            one_next, one = model.step(state.row(i), actions[i:i + 1])
            for a, b in zip(one_next, nxt):
                np.testing.assert_array_equal(a[0], b[i])
            for field in ("reward", "delay", "signal", "handover", "reached", "collided",
                          "handovers", "distance_m", "rsrp_dbm", "path_serving_rsrp_dbm",
                          "path_dt_s", "path_samples"):
                np.testing.assert_array_equal(getattr(one, field)[0], getattr(out, field)[i],
                                              err_msg=field)
        seen["reached"] += out.reached.sum()
        seen["collided"] += out.collided.sum()
        seen["handovers"] += out.handovers.sum()
        done = out.reached | out.collided
        fresh = _states(model, rng, n)
        state = TaskState(*(np.where(done[:, None], f, s) if s.ndim == 2 else
                            np.where(done, f, s) for s, f in zip(nxt, fresh)))
    assert all(v > 0 for v in seen.values()), seen


def test_padding_repeats_the_last_sample_for_no_time(thesis):
    rng = np.random.default_rng(3)
    state = _states(thesis, rng, 60)
    _, out = thesis.step(state, rng.integers(8, size=60))
    s = thesis.n_samples_max
    assert out.path_serving_rsrp_dbm.shape == out.path_dt_s.shape == (60, s) == (60, 75)
    cut = np.flatnonzero(out.path_samples < s)
    assert cut.size  # some paths ended early (goal or collision)
    for i in cut:
        k = out.path_samples[i]
        assert np.all(out.path_dt_s[i, k:] == 0.0) and np.all(out.path_dt_s[i, :k] > 0)
        assert np.all(out.path_serving_rsrp_dbm[i, k:] == out.path_serving_rsrp_dbm[i, k - 1])


def test_step_paths_with_the_backend_path_equals_step(thesis):
    """The MuJoCo env's route (motion from a backend, the rest from the model) gives the
    model's own numbers when the backend is the kinematic one."""
    rng = np.random.default_rng(4)
    state = _states(thesis, rng, 40)._replace(time_s=np.zeros(40))
    actions = rng.integers(8, size=40)
    nxt, out = thesis.step(state, actions)
    backend = make_backend("kinematic", thesis.layout, params=thesis.robot_params)
    for i in range(40):
        backend.place((state.x[i], state.y[i], state.yaw[i]))
        backend.time = 0.0
        res = backend.step_decision(float(HEADINGS_RAD[actions[i]]), thesis.step_length)
        one_next, one = thesis.step_paths(state.row(i), [res.positions], [res.times],
                                          [res.collided], [res.distance_m], [res.pose])
        assert one.reward[0] == out.reward[i] and one.reached[0] == out.reached[i]
        np.testing.assert_array_equal(one.path_serving_rsrp_dbm[0], out.path_serving_rsrp_dbm[i])
        np.testing.assert_array_equal(one_next.timers[0], nxt.timers[i])
        assert one_next.time_s[0] == nxt.time_s[i]


@pytest.mark.parametrize("actions", [np.array([8]), np.array([-1]), np.array([1.0]),
                                     np.array([1, 2]), np.array([[1]])])
def test_bad_actions_are_a_value_error(thesis, actions):
    state, _ = thesis.reset([20.0], [10.0], [0.0])
    with pytest.raises(ValueError, match="actions must be"):
        thesis.step(state, actions)


@pytest.mark.parametrize("name", ["thesis", "three_cell"])
def test_single_robot_readout_equals_the_batched_readout(name, thesis, three_cell):
    """`readout.info_row` and the one-robot `observations` (Python floats) give the entries,
    values and types of `row_info` over `info_arrays` / the N-robot observations."""
    from gymnasium import spaces

    from camp_mujoco.envs.readout import (info_arrays, info_row, observations, row_info,
                                          step_info_arrays)

    model = {"thesis": thesis, "three_cell": three_cell}[name]
    structure = {"x": 0, "y": 1, "yaw": 2, "serving_rsrp_dbm": 3, "serving_cell": 4}
    space = spaces.Box(np.array([1.0, 1.0, -3.0, -100.0, 0.0], np.float32),
                       np.array([30.0, 20.0, 3.0, -50.0, 1.0], np.float32))
    rng = np.random.default_rng(5)
    states = _states(model, rng, 40)
    nxt, out = model.step(states, rng.integers(8, size=40), want_paths=True)
    batch_obs = observations(space, structure, nxt, out.rsrp_dbm)
    arrays = info_arrays(model, nxt, out.rsrp_dbm, handovers=out.handovers,
                         handover_count=out.handovers + 3, distance_m=out.distance_m,
                         reached=out.reached, collided=out.collided)
    arrays.update(step_info_arrays(out))
    for i in range(40):
        one = out._replace(**{f: getattr(out, f)[i:i + 1] for f in out._fields if f != "paths"})
        want = row_info(arrays, i)
        got = info_row(model, nxt.row(i), out.rsrp_dbm[i:i + 1], handovers=int(out.handovers[i]),
                       handover_count=int(out.handovers[i]) + 3,
                       distance_m=float(out.distance_m[i]), reached=bool(out.reached[i]),
                       collided=bool(out.collided[i]), out=one)
        assert list(got) == list(want)
        for key, value in want.items():
            assert type(got[key]) is type(value), key
            np.testing.assert_array_equal(got[key], value, err_msg=key)
        np.testing.assert_array_equal(
            observations(space, structure, nxt.row(i), out.rsrp_dbm[i:i + 1]), batch_obs[i:i + 1])


def test_readout_of_lidar_ranges_one_robot_equals_batched(thesis):
    """The scan entries (`observation_structure(..., scan_beams)`, last) are clipped to
    [0, range_max] and the one-robot path equals the N-robot one; a structure with scan
    entries needs the scan."""
    from camp_mujoco.envs.readout import observation_space, observation_structure, observations

    structure = observation_structure(True, True, scan_beams=6)
    assert list(structure)[-6:] == [f"scan_{i}" for i in range(6)]
    space = observation_space(thesis.layout, thesis.radio_map.n_cells, structure,
                              scan_range_max=4.0)
    assert space.low[-6:].tolist() == [0.0] * 6 and space.high[-6:].tolist() == [4.0] * 6
    rng = np.random.default_rng(7)
    states = _states(thesis, rng, 12)
    nxt, out = thesis.step(states, rng.integers(8, size=12))
    scan = rng.uniform(-1.0, 5.0, size=(12, 6))
    batch = observations(space, structure, nxt, out.rsrp_dbm, scan)
    np.testing.assert_array_equal(batch[:, -6:], np.clip(scan, 0.0, 4.0).astype(np.float32))
    np.testing.assert_array_equal(batch[:, :5], observations(
        observation_space(thesis.layout, thesis.radio_map.n_cells,
                          observation_structure(True, True)),
        observation_structure(True, True), nxt, out.rsrp_dbm))
    for i in range(12):
        np.testing.assert_array_equal(
            observations(space, structure, nxt.row(i), out.rsrp_dbm[i:i + 1], scan[i:i + 1]),
            batch[i:i + 1])
    with pytest.raises(ValueError, match="lidar ranges"):
        observations(space, structure, nxt, out.rsrp_dbm)
    with pytest.raises(ValueError, match="scan_range_max"):
        observation_space(thesis.layout, thesis.radio_map.n_cells, structure)
