"""The env's fast radio paths equal the straightforward definitions, bit for bit:
the single-gather bilinear lookup, the A3 quiet-patch shortcut and the float loop of
`A3HandoverTracker.update_path`."""

from __future__ import annotations

import numpy as np
import pytest

from camp_mujoco.radio import A3HandoverTracker
from camp_mujoco.radio.handover import a3_quiet_patches
from camp_mujoco.radio.radiomap import SAMPLED_MAPS
from camp_mujoco.scenario import load_scenario


@pytest.fixture(scope="module", params=["thesis", "three_cell"])
def radio_map(request):
    return load_scenario(request.param).radio_map


def reference_bilinear(rm, grid: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The vectorised lookup as it was written first: grid (C, ny, nx) at xy (N, 2)."""
    ny, nx = rm.shape
    table = np.moveaxis(np.asarray(grid, np.float64), 0, -1).reshape(ny * nx, -1)
    f = (xy - (float(rm.x[0]), float(rm.y[0]))) * (1.0 / rm.resolution)
    np.maximum(f, 0.0, out=f)
    np.minimum(f, (nx - 1.0, ny - 1.0), out=f)
    i2 = np.minimum(f.astype(np.intp), (nx - 2, ny - 2))
    t = f - i2
    tx, ty = t[:, 0:1], t[:, 1:2]
    i = i2[:, 1] * nx + i2[:, 0]
    a, b, c, d = table[i], table[i + 1], table[i + nx], table[i + nx + 1]
    return (a + (b - a) * tx) * (1.0 - ty) + (c + (d - c) * tx) * ty


def points(rm, n: int, seed: int = 0) -> np.ndarray:
    """(n, 2) points over the hall and a margin outside it (the clamped edge)."""
    xmin, xmax, ymin, ymax = rm.extent
    rng = np.random.default_rng(seed)
    xy = rng.uniform((xmin - 1.0, ymin - 1.0), (xmax + 1.0, ymax + 1.0), size=(n, 2))
    xy[:4] = [(xmin, ymin), (xmax, ymax), (float(rm.x[-1]), float(rm.y[-1])),
              (float(rm.x[0]), float(rm.y[0]))]
    return xy


def test_rsrp_at_and_rsrp_along_match_the_reference_bitwise(radio_map):
    xy = points(radio_map, 5000)
    want = reference_bilinear(radio_map, radio_map.rsrp_dbm, xy)
    got = radio_map.rsrp_at(xy)
    assert got.shape == want.shape and got.flags.c_contiguous
    np.testing.assert_array_equal(got, want)
    along, patch = radio_map.rsrp_along(np.ascontiguousarray(xy.T))
    np.testing.assert_array_equal(along.T, want)
    ny, nx = radio_map.shape
    ix, iy = patch % nx, patch // nx
    assert (ix <= nx - 2).all() and (iy <= ny - 2).all()
    inside = (radio_map.x[ix] <= xy[:, 0]) & (xy[:, 0] <= radio_map.x[ix + 1])
    assert inside.mean() > 0.9  # all but the clamped points outside the centres


def test_rsrp_points_equal_rsrp_along_bitwise(radio_map):
    """The Python-float lookup of a few points against the array one, edges included."""
    xy = points(radio_map, 3000, seed=8)
    want = radio_map.rsrp_along(np.ascontiguousarray(xy.T))[0].T
    got = radio_map.rsrp_points(xy[:, 0].tolist(), xy[:, 1].tolist())
    assert len(got) == len(xy) and all(type(v) is float for v in got[0])
    np.testing.assert_array_equal(np.array(got), want)


def test_rsrp_along_takes_strided_rows(radio_map):
    rows = np.ascontiguousarray(points(radio_map, 300, seed=1).T)
    view = rows[:, 1::2]  # what the env passes: every other tick of a path
    np.testing.assert_array_equal(radio_map.rsrp_along(view)[0],
                                  radio_map.rsrp_along(np.ascontiguousarray(view))[0])


def test_rsrp_along_within_a_disc_skips_only_a_no_op_clamp(radio_map):
    """Points within r of a centre anywhere in (and just outside) the hall, as a decision
    states them: the same values whether or not the clamp runs."""
    rng = np.random.default_rng(5)
    xmin, xmax, ymin, ymax = radio_map.extent
    for _ in range(300):
        x, y = rng.uniform((xmin - 0.5, ymin - 0.5), (xmax + 0.5, ymax + 0.5))
        r = float(rng.uniform(0.0, 1.5))
        angle = rng.uniform(0.0, 2 * np.pi, 40)
        rows = np.array([x + r * rng.uniform(0, 1, 40) * np.cos(angle),
                         y + r * rng.uniform(0, 1, 40) * np.sin(angle)])
        rows[:, :2] = [[x + r, x - r], [y, y]]  # the disc's extremes
        got, patch = radio_map.rsrp_along(rows, (float(x), float(y), r))
        want, want_patch = radio_map.rsrp_along(rows)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(patch, want_patch)


@pytest.mark.parametrize("name", SAMPLED_MAPS)
def test_sample_matches_the_reference_bitwise(radio_map, name):
    xy = points(radio_map, 2000, seed=2)
    grid = (radio_map.serving_rsrp_dbm if name == "serving_rsrp_dbm"
            else getattr(radio_map, name))
    np.testing.assert_array_equal(radio_map.sample(name, xy),
                                  reference_bilinear(radio_map, grid[None], xy)[:, 0])


def entering(rsrp_row: np.ndarray, serving: int, hys: float, off: float) -> bool:
    cond = rsrp_row - hys > rsrp_row[serving] + off
    cond[serving] = False
    return bool(cond.any())


@pytest.mark.parametrize("hys, off", [(3.0, 0.0), (0.0, 0.0), (1.0, 2.0), (2.0, -1.0)])
def test_quiet_patches_are_quiet_everywhere(radio_map, hys, off):
    """No interpolated point of a quiet patch meets the entering condition; with the
    scenario's hysteresis most of the map is quiet for the strongest cell."""
    quiet = a3_quiet_patches(radio_map.rsrp_dbm, hys, off)
    xy = points(radio_map, 20000, seed=3)
    rsrp, patch = radio_map.rsrp_along(np.ascontiguousarray(xy.T))
    for p in range(radio_map.n_cells):
        in_quiet = quiet[p, patch]
        assert in_quiet.any()
        cond = (rsrp - hys > rsrp[p] + off)
        cond[p] = False
        assert not cond.any(axis=0)[in_quiet].any()
    if (hys, off) == (3.0, 0.0):  # quiet almost everywhere for the strongest cell
        strongest = radio_map.serving_cell.reshape(-1)
        assert quiet[strongest, np.arange(len(strongest))].mean() > 0.9


def test_quiet_patches_by_brute_force_on_a_small_grid():
    """Exhaustive on a random 3-cell grid: a patch is quiet iff the four corner
    differences stay below Hys + Off (minus the margin) for every neighbour."""
    rng = np.random.default_rng(4)
    grid = rng.normal(-90.0, 4.0, size=(3, 6, 7))
    hys, off = 3.0, 0.5
    quiet = a3_quiet_patches(grid, hys, off).reshape(3, 6, 7)
    for p in range(3):
        for iy in range(6):
            for ix in range(7):
                if iy == 5 or ix == 6:
                    assert not quiet[p, iy, ix]
                    continue
                corners = grid[:, iy:iy + 2, ix:ix + 2]
                worst = max((corners[n] - corners[p]).max() for n in range(3) if n != p)
                assert quiet[p, iy, ix] == (worst < hys + off - 1e-6)


def reference_update_path(tracker: A3HandoverTracker, rsrp: np.ndarray, dt: np.ndarray):
    serving = []
    before = tracker.n_handovers
    for row, d in zip(rsrp, dt):
        tracker.update(row, float(d))
        serving.append(tracker.serving)
    return tracker.n_handovers - before, np.array(serving, dtype=int)


def make_tracker(hys, off, ttt, n, start):
    t = A3HandoverTracker(hys, off, ttt, n)
    t.reset(start)
    return t


@pytest.mark.parametrize("n_cells", [2, 3, 4])
@pytest.mark.parametrize("ttt", [0.0, 0.04, 0.256, 0.5])
def test_update_path_equals_repeated_update(n_cells, ttt):
    """Random walks around the handover band, started with timers already running."""
    rng = np.random.default_rng(10 * n_cells + int(ttt * 1000))
    handovers = running = 0
    for trial in range(40):
        hys = float(rng.choice([0.0, 1.0, 3.0]))
        off = float(rng.choice([0.0, 1.5, -1.0]))
        steps = rng.normal(0.0, 0.6, size=(120, n_cells)).cumsum(axis=0)
        rsrp = -85.0 + steps + rng.normal(0.0, 1.0, size=n_cells)
        dt = np.full(len(rsrp), 0.04)
        dt[rng.integers(len(dt), size=5)] = rng.uniform(0.0, 0.1, size=5)
        fast = make_tracker(hys, off, ttt, n_cells, rsrp[0])
        slow = make_tracker(hys, off, ttt, n_cells, rsrp[0])
        boost = np.array([0.0] + [5.0] * (n_cells - 1))
        for pre in rsrp[:int(rng.integers(0, 6))]:  # leave a timer running, maybe
            fast.update(pre + boost, 0.04)
            slow.update(pre + boost, 0.04)
        for chunk in np.array_split(np.arange(len(rsrp)), 4):
            running += bool((fast.timers_s > 0).any())
            got = fast.update_path(rsrp[chunk], dt[chunk])
            handovers += got[0]
            want = reference_update_path(slow, rsrp[chunk], dt[chunk])
            assert got[0] == want[0]
            np.testing.assert_array_equal(got[1], want[1])
            assert fast.serving == slow.serving and fast.n_handovers == slow.n_handovers
            np.testing.assert_array_equal(fast.timers_s, slow.timers_s)
    assert handovers > 20  # the float loop was exercised ...
    assert running > 5 or ttt <= 0.04  # ... and so were timers carried into a path


def test_skip_quiet_equals_update_path_on_a_quiet_path():
    t = make_tracker(3.0, 0.0, 0.256, 2, [-70.0, -90.0])
    t.update([-80.0, -76.0], 0.1)  # B - 3 > A: the timer runs
    assert t.timers_s[1] >= 0
    other = make_tracker(3.0, 0.0, 0.256, 2, [-70.0, -90.0])
    other.update([-80.0, -76.0], 0.1)
    quiet = np.array([[-80.0, -78.0], [-75.0, -80.0]])
    assert other.update_path(quiet, np.array([0.04, 0.04]))[0] == 0
    t.skip_quiet()
    assert t.serving == other.serving and t.n_handovers == other.n_handovers
    np.testing.assert_array_equal(t.timers_s, other.timers_s)
    with pytest.raises(RuntimeError):
        A3HandoverTracker(3.0, 0.0, 0.1, 2).skip_quiet()


def test_pickle_leaves_out_the_patch_tables_and_rebuilds_them(radio_map):
    import pickle

    xy = points(radio_map, 50, seed=6)
    want = radio_map.rsrp_at(xy)  # builds the rsrp patch table
    clone = pickle.loads(pickle.dumps(radio_map))
    assert not any(k.startswith("corners_") for k in clone._lut)
    np.testing.assert_array_equal(clone.rsrp_at(xy), want)


def test_patch_lookups_equal_rsrp_along_bitwise(radio_map):
    """`bilinear_patches` + `rsrp_in_patches` / `cell_rsrp_in_patches` against the full
    lookup, on (2, N) rows and on a strided (2, N, S) view, points outside the hall too."""
    xy = points(radio_map, 3000, seed=3)
    rows = np.ascontiguousarray(xy.T)
    want, want_patch = radio_map.rsrp_along(rows)
    patch, t = radio_map.bilinear_patches(rows)
    np.testing.assert_array_equal(patch, want_patch)
    np.testing.assert_array_equal(radio_map.rsrp_in_patches(patch, t), want)
    cells = np.random.default_rng(4).integers(radio_map.n_cells, size=len(xy))
    index = cells * (radio_map.shape[0] * radio_map.shape[1]) + patch
    got = radio_map.cell_rsrp_in_patches(index, t)
    assert got.shape == (len(xy),)
    np.testing.assert_array_equal(got, want[cells, np.arange(len(xy))])
    with_cells, t_cells = radio_map.bilinear_patches(rows, cells=cells)
    np.testing.assert_array_equal(with_cells, index)
    np.testing.assert_array_equal(t_cells, t)
    # (N, S) indices with (2, N, S) fractions: the same values, shaped as the index
    got2 = radio_map.cell_rsrp_in_patches(index.reshape(60, 50), t.reshape(2, 60, 50))
    np.testing.assert_array_equal(got2.reshape(-1), got)
    # (N, 2, S) paths as a decision holds them, passed as a transposed view
    paths = np.ascontiguousarray(xy.reshape(60, 50, 2).transpose(0, 2, 1))
    p3, t3 = radio_map.bilinear_patches(paths.transpose(1, 0, 2))
    assert p3.shape == (60, 50) and t3.shape == (2, 60, 50) and t3.flags.c_contiguous
    np.testing.assert_array_equal(p3.reshape(-1), want_patch)
    np.testing.assert_array_equal(t3.reshape(2, -1), t)
    with pytest.raises(ValueError, match="shape"):
        radio_map.bilinear_patches(xy)  # (N, 2), not (2, N)


def test_bilinear_patches_within_discs_skips_only_a_no_op_clamp(radio_map):
    """Discs of many robots at once: the clamp is skipped only when every disc is inside,
    and the values equal the clamped lookup either way."""
    rng = np.random.default_rng(6)
    xmin, xmax, ymin, ymax = radio_map.extent
    for trial in range(60):
        m = 8
        inside = trial % 2 == 0
        margin = 2.0 if inside else -0.5
        cx = rng.uniform(xmin + margin, xmax - margin, m)
        cy = rng.uniform(ymin + margin, ymax - margin, m)
        r = rng.uniform(0.0, 1.5, m)
        angle = rng.uniform(0.0, 2 * np.pi, (m, 30))
        reach = r[:, None] * rng.uniform(0, 1, (m, 30))
        rows = np.stack([cx[:, None] + reach * np.cos(angle), cy[:, None] + reach * np.sin(angle)])
        rows[0, :, 0], rows[0, :, 1] = cx + r, cx - r  # the discs' extremes
        flat = rows.reshape(2, -1)
        want, want_patch = radio_map.rsrp_along(flat)
        patch, t = radio_map.bilinear_patches(rows, (cx, cy, r))
        np.testing.assert_array_equal(patch.reshape(-1), want_patch)
        np.testing.assert_array_equal(radio_map.rsrp_in_patches(patch.reshape(-1),
                                                                t.reshape(2, -1)), want)


def reference_update_paths(tracker, rsrp, dt, n_samples, serving, timers):
    """`update_path` path by path, from each path's own state."""
    out = []
    for j in range(rsrp.shape[1]):
        k = int(n_samples[j])
        tracker.serving, tracker.timers_s, tracker.n_handovers = int(serving[j]), \
            np.array(timers[j], dtype=float), 0
        ho, after = tracker.update_path(rsrp[:, j, :k].T, dt[j, :k])
        out.append((ho, after, tracker.serving, tracker.timers_s.copy()))
    return out


@pytest.mark.parametrize("n_cells", [2, 3])
@pytest.mark.parametrize("ttt", [0.0, 0.04, 0.256])
def test_update_paths_equals_update_path_per_path(n_cells, ttt):
    """Random walks through the band (several handovers a path, back and forth), cut
    paths, timers running at the start, varying sample times."""
    rng = np.random.default_rng(100 * n_cells + int(ttt * 1000))
    m, s_len = 40, 75
    ho_total = 0
    for trial in range(6):
        hys, off = float(rng.choice([0.0, 1.0, 3.0])), float(rng.choice([0.0, -1.0, 1.5]))
        steps = rng.normal(0.0, 1.0, size=(n_cells, m, s_len)).cumsum(axis=2)
        rsrp = -85.0 + steps + rng.normal(0.0, 2.0, size=(n_cells, m, 1))
        rsrp[:, :5] = -85.0 + np.arange(n_cells)[:, None, None]  # constant paths
        dt = np.full((m, s_len), 0.04)
        dt[:, 0] = rng.uniform(0.0, 0.06, m)
        n_samples = rng.integers(1, s_len + 1, size=m)
        n_samples[::3] = s_len
        serving = rng.integers(n_cells, size=m)
        timers = np.where(rng.random((m, n_cells)) < 0.3, rng.uniform(0, 0.3, (m, n_cells)),
                          -1.0)
        tracker = A3HandoverTracker(hys, off, ttt, n_cells)
        ho, after, end, end_timers = tracker.update_paths(rsrp, dt, n_samples, serving, timers)
        want = reference_update_paths(A3HandoverTracker(hys, off, ttt, n_cells), rsrp, dt,
                                      n_samples, serving, timers)
        for j, (w_ho, w_after, w_end, w_timers) in enumerate(want):
            k = int(n_samples[j])
            assert ho[j] == w_ho and end[j] == w_end
            np.testing.assert_array_equal(after[j, :k], w_after)
            assert (after[j, k:] == w_after[-1]).all()  # the padding repeats the last
            np.testing.assert_array_equal(end_timers[j], w_timers)
        ho_total += int(ho.sum())
    assert ho_total > 30


def test_update_paths_checks_its_arguments():
    tracker = A3HandoverTracker(3.0, 0.0, 0.1, 2)
    rsrp, dt = np.full((2, 3, 4), -80.0), np.full((3, 4), 0.04)
    good = (rsrp, dt, np.array([4, 4, 1]), np.array([0, 1, 0]), np.full((3, 2), -1.0))
    assert tracker.update_paths(*good)[0].tolist() == [0, 0, 0]
    for i, bad in [(0, np.full((3, 3, 4), -80.0)), (2, np.array([4, 0, 1])),
                   (2, np.array([4, 5, 1])), (3, np.array([0, 2, 0])),
                   (1, np.full((3, 4), -0.01)), (4, np.full((3, 3), -1.0))]:
        args = list(good)
        args[i] = bad
        with pytest.raises(ValueError, match="update_paths"):
            tracker.update_paths(*args)
