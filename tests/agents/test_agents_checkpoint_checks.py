"""Checkpoints with unusable numbers or tampered headers are refused with CheckpointError
(issue #15 items 4 and 9), and `npz_problem` reads only headers."""

import json
import zipfile

import numpy as np
import pytest
from gymnasium import spaces

from camp_mujoco.agents import CheckpointError, GridQuantizer, HybridQAgent
from camp_mujoco.files.npz import npz_problem

BOX2 = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64)


@pytest.fixture
def saved(tmp_path):
    q = GridQuantizer(low=[-1, -1], high=[1, 1], bins=[2, 2])
    agent = HybridQAgent(BOX2, spaces.Discrete(2), q, vq_every=0, seed=1)
    agent.observe([0.1, 0.2], 1, 1.0, [0.3, 0.4], False)
    agent.end_episode()
    return agent.save(tmp_path / "agent.npz")


def _rewrite(path, **changes):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    for key, change in changes.items():
        arrays[key] = change(arrays[key])
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _set(field, value):
    def change(arr):
        doc = json.loads(str(arr[()]))
        doc[field] = value
        return np.array(json.dumps(doc))
    return change


def _poison(value):
    def change(arr):
        arr = arr.copy()
        arr.flat[0] = value
        return arr
    return change


CASES = {
    "NaN in the Q-table": ({"q_table": _poison(np.nan)}, "'q_table' holds NaN or inf"),
    "inf in the Q-table": ({"q_table": _poison(np.inf)}, "'q_table' holds NaN or inf"),
    "NaN codevector": ({"quantizer/mu": _poison(np.nan)}, "'quantizer/mu' holds NaN"),
    "negative visits": ({"visit_counts": _poison(-1.0)}, "negative counts"),
    "epsilon NaN": ({"counters": _set("epsilon", float("nan"))}, "counters.epsilon = nan"),
    "epsilon 5": ({"counters": _set("epsilon", 5)}, "counters.epsilon = 5"),
    "episodes Infinity": ({"counters": _set("episodes", float("inf"))}, "counters.episodes = inf"),
    "bit generator 'seed'": ({"rng": _set("bit_generator", "seed")},
                             "rng.bit_generator = 'seed'"),
    "bit generator unknown": ({"quantizer_rng": _set("bit_generator", "Xoshiro")},
                              "quantizer_rng.bit_generator"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_unusable_numbers_are_refused(saved, case):
    changes, message = CASES[case]
    _rewrite(saved, **changes)
    state = np.random.get_state()[1][:4].copy()
    with pytest.raises(CheckpointError) as info:
        HybridQAgent.load(saved)
    assert str(saved) in str(info.value) and message in str(info.value)
    np.testing.assert_array_equal(np.random.get_state()[1][:4], state)  # no np.random.seed()


def _huge_header(path, member):
    """Replace ``member`` with an .npy header claiming 8 TB of float64 and 16 bytes of data."""
    with zipfile.ZipFile(path) as z:
        entries = {i.filename: z.read(i) for i in z.infolist()}
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    entries[member] = buf.getvalue() + b"\0" * 16
    with zipfile.ZipFile(path, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)


def test_npy_header_claiming_a_huge_array_in_a_checkpoint(saved):
    _huge_header(saved, "q_table.npy")
    assert "claims 8000000000000 bytes" in npz_problem(saved)
    with pytest.raises(CheckpointError, match="claims 8000000000000 bytes"):
        HybridQAgent.load(saved)


def test_npy_header_claiming_a_huge_array_in_a_radio_map(tmp_path):
    from camp_mujoco.radio import RadioMapError
    from camp_mujoco.radio.io import load_radio_map
    from camp_mujoco.resources import data_dir

    path = tmp_path / "map.radio.npz"
    path.write_bytes((data_dir() / "open_hall.radio.npz").read_bytes())
    load_radio_map(path)  # readable before
    _huge_header(path, "rsrp_dbm.npy")
    with pytest.raises(RadioMapError, match="claims 8000000000000 bytes") as info:
        load_radio_map(path)
    assert str(path) in str(info.value)


def test_npz_problem_accepts_real_files_and_caps_the_total(saved):
    assert npz_problem(saved) is None
    assert "more than the 10 accepted" in npz_problem(saved, max_bytes=10)
