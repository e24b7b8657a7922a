"""Property-based fuzzing of every user file the package reads (issue #15): scenario TOML
files, measurement CSV files and agent checkpoints.

Each generated file either works (a scenario loads and its env runs 5 decisions; a CSV
gives a finite radio map; a checkpoint gives an agent that acts) or raises the module's own
error naming the file (and, for scenarios, the field). Any other exception type fails the
test, and so does a peak of traced memory above `MEMORY_BOUND` for one example.
"""

from __future__ import annotations

import copy
import json
import math
import os
import tomllib
import tracemalloc
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from camp_mujoco.resources import data_dir
from camp_mujoco.scenario import ScenarioError, list_scenarios, load_scenario

#: Peak Python/numpy allocation of one example (tracemalloc), far above a 200 x 200 map.
MEMORY_BOUND = 512 * 2**20

#: 60 reproducible examples per test; CAMP_FUZZ_EXAMPLES=N CAMP_FUZZ_RANDOM=1 for a longer,
#: randomised search.
FUZZ = settings(max_examples=int(os.environ.get("CAMP_FUZZ_EXAMPLES", 60)),
                deadline=timedelta(seconds=60),
                derandomize=not os.environ.get("CAMP_FUZZ_RANDOM"),
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


class _Peak:
    """Traced peak memory of a block [bytes]."""

    def __enter__(self):
        tracemalloc.start()
        return self

    def __exit__(self, *exc):
        self.bytes = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return False


# ----------------------------------------------------------------------------- TOML
def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a valid TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value))


def to_toml(doc: dict) -> str:
    """Top-level keys, then tables, then arrays of tables (enough for the scenario schema
    and for any mutated value, written inline)."""
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in doc.items()
             if not isinstance(v, dict) and not (isinstance(v, list) and v
                                                 and all(isinstance(i, dict) for i in v))]
    for key, value in doc.items():
        if isinstance(value, dict):
            lines.append(f"\n[{json.dumps(key)}]")
            lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()]
    for key, value in doc.items():
        if isinstance(value, list) and value and all(isinstance(i, dict) for i in value):
            for item in value:
                lines.append(f"\n[[{json.dumps(key)}]]")
                lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


SHIPPED = {name: tomllib.loads((data_dir() / f"{name}.toml").read_text())
           for name in list_scenarios()}

ODD_VALUES = st.sampled_from([
    float("nan"), float("inf"), -float("inf"), 10**400, -(10**400), 2**70, 1e300, -1e300,
    0, 0.0, -1, -3.5, 1e-9, 1e6, 500, "", "x" * 5000, "wide", True, False, [], [1.0],
    [1.0, 2.0, 3.0], [float("nan"), 1.0], {}, {"a": 1}, -15.5, 15.0, 0.5, 7,
])


def _paths(doc, prefix=()):
    """Every (path) to a value in a parsed scenario."""
    for key, value in (doc.items() if isinstance(doc, dict) else enumerate(doc)):
        yield prefix + (key,)
        if isinstance(value, (dict, list)):
            yield from _paths(value, prefix + (key,))


def _parent(doc, path):
    node = doc
    for key in path[:-1]:
        node = node[key]
    return node


@st.composite
def mutated_scenarios(draw):
    name = draw(st.sampled_from(sorted(SHIPPED)))
    doc = copy.deepcopy(SHIPPED[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        kind = draw(st.sampled_from(["delete", "replace", "replace", "racks", "name"]))
        if kind == "racks":
            n = draw(st.sampled_from([50, 400, 1001]))
            w, d = doc.get("hall", {}).get("size", [40.0, 40.0]) if isinstance(
                doc.get("hall"), dict) else (40.0, 40.0)
            doc["shelves"] = [{"name": f"r{i}", "min": [1.0 + (i % 40) * 0.9, 12.0 + (i // 40) * 0.5],
                               "max": [1.3 + (i % 40) * 0.9, 12.2 + (i // 40) * 0.5],
                               "height": 1.0} for i in range(n)]
            continue
        if kind == "name":
            doc["name"] = "n" * draw(st.sampled_from([1, 300, 20000]))
            continue
        if not paths:
            continue
        path = draw(st.sampled_from(paths))
        parent = _parent(doc, path)
        if kind == "delete":
            if isinstance(parent, dict):
                del parent[path[-1]]
            elif parent:
                parent.pop(path[-1])
        else:
            parent[path[-1]] = draw(ODD_VALUES)
    return name, doc


def _run_five_decisions(path: Path) -> None:
    import gymnasium as gym

    import camp_mujoco  # noqa: F401

    env = gym.make("camp_mujoco/CampNav-v0", scenario=str(path))
    obs, _ = env.reset(seed=0)
    for action in range(5):
        obs, reward, terminated, truncated, _ = env.step(action)
        assert np.isfinite(obs).all() and math.isfinite(reward)
        if terminated or truncated:
            env.reset(seed=1)
    env.close()


@pytest.mark.slow
@FUZZ
@given(case=mutated_scenarios())
def test_fuzzed_scenarios_load_and_run_or_name_file_and_field(tmp_path, case):
    _, doc = case
    path = tmp_path / "fuzz.toml"
    path.write_text(to_toml(doc))
    for stale in tmp_path.glob("*.radio.npz"):
        stale.unlink()
    with _Peak() as peak:
        try:
            load_scenario(path)
        except ScenarioError as exc:
            assert str(path) in str(exc) and exc.field, exc
            assert "\n" not in str(exc)
            event(f"ScenarioError {exc.field.split('[')[0]}")
        else:
            _run_five_decisions(path)
            event("loaded and ran")
    assert peak.bytes < MEMORY_BOUND, peak.bytes


# ----------------------------------------------------------------------------- CSV
CSV_CELLS = st.sampled_from(["a", "b", "0", "1", "7", "zz", "", "a,b", "é"])
CSV_NUMBERS = st.one_of(
    st.floats(-5.0, 25.0, allow_nan=False).map(lambda v: f"{v:.3f}"),
    st.sampled_from(["nan", "inf", "-inf", "1e30", "500", "-200", "", "x", "1" + "0" * 400,
                     "  3.5 ", "0x10", "1_000"]),
)
CSV_RSRP = st.one_of(st.floats(-150.0, -40.0, allow_nan=False).map(lambda v: f"{v:.2f}"),
                     CSV_NUMBERS)


@st.composite
def csv_files(draw):
    header = draw(st.sampled_from(["x,y,cell_id,rsrp_dbm", "\ufeffx,y,cell_id,rsrp_dbm",
                                   "x,y,cell_id,rsrp_dbm,extra", "x,y,cell,rsrp_dbm", ""]))
    extra = ",0" if header.endswith("extra") else ""
    valid = st.tuples(st.floats(0.0, 20.0).map(lambda v: f"{v:.3f}"),
                      st.floats(0.0, 10.0).map(lambda v: f"{v:.3f}"),
                      st.sampled_from(["a", "b", "0", "1"]),
                      st.floats(-150.0, -40.0).map(lambda v: f"{v:.2f}"))
    rows = [",".join(r) + extra for r in draw(st.lists(valid, min_size=0, max_size=60))]
    corners = [f"{x},{y},{c},{-60 - x - y:.1f}{extra}"
               for x, y in ((0, 0), (20, 0), (0, 10), (20, 10), (7, 3)) for c in ("a", "b")]
    if draw(st.booleans()):
        rows = corners + rows
    for _ in range(draw(st.integers(0, 3))):  # a few odd rows, anywhere
        odd = ",".join(draw(st.tuples(CSV_NUMBERS, CSV_NUMBERS, CSV_CELLS, CSV_RSRP))) + extra
        rows.insert(draw(st.integers(0, len(rows))), odd)
    if rows and draw(st.booleans()):
        rows.append(rows[0])  # an exact repetition
    text = "\n".join([header, *rows]) + "\n"
    encoding = draw(st.sampled_from(["utf-8", "utf-8", "utf-8", "latin-1"]))
    return text.encode(encoding, errors="replace")


@FUZZ
@given(data=csv_files())
def test_fuzzed_csv_imports_give_a_map_or_a_csv_error(tmp_path, data):
    from camp_mujoco.radio import RadioMapError
    from camp_mujoco.radio.io import import_measurements_csv
    from camp_mujoco.world.layout import Goal, Layout, Rect

    layout = Layout(width=20.0, depth=10.0, resolution=0.5, obstacles=(),
                    start_region=Rect(1, 1, 2, 2), goal=Goal(15, 5, 1.0), robot_radius=0.3)
    path = tmp_path / "fuzz.csv"
    path.write_bytes(data)
    with _Peak() as peak:
        try:
            rm = import_measurements_csv(path, layout, ["a", "b"], progress=False)
        except RadioMapError as exc:  # CsvError is one
            assert str(path) in str(exc) and "\n" not in str(exc), exc
            event("CsvError")
        else:
            event("imported")
            assert np.isfinite(rm.rsrp_dbm).all()
            assert (rm.rsrp_dbm >= -156).all() and (rm.rsrp_dbm <= -31).all()
    assert peak.bytes < MEMORY_BOUND, peak.bytes


# ----------------------------------------------------------------------------- checkpoints
@pytest.fixture(scope="module")
def checkpoint_bytes(tmp_path_factory):
    from camp_mujoco.experiments.config import load_config
    from camp_mujoco.experiments.training import FINAL_AGENT, train

    out = tmp_path_factory.mktemp("ckpt")
    train(load_config("oda", ["training.episodes=2", "training.eval_every=2",
                              "training.eval_starts=1", "training.checkpoint_every=2",
                              "quantizer.params.K_max=8", "agent.replay_capacity=64"]),
          out, progress=False)
    return (out / FINAL_AGENT).read_bytes()


JSON_ODD = st.sampled_from([None, True, -1, 0, 5, 2**80, float("nan"), float("inf"), "seed",
                            "PCG64", [], ["grid"], {}, {"bit_generator": "seed"}, 1e308])


#: JSON entries of a checkpoint and the fields the fuzzer overwrites in each.
JSON_FIELDS = {
    "config": ["agent", "quantizer", "observation_space", "action_space", "format"],
    "counters": ["epsilon", "alpha", "vq_step", "episodes", "steps"],
    "rng": ["bit_generator", "state", "has_uint32"],
    "quantizer_rng": ["bit_generator", "state"],
    "training_state": ["config", "episode", "curve", "counters", "scenario_hash", "format"],
}


def _arrays(data: bytes, tmp: Path) -> dict:
    src = tmp / "src.npz"
    src.write_bytes(data)
    with np.load(src, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@st.composite
def checkpoint_mutations(draw, keys):
    kind = draw(st.sampled_from(["bytes", "truncate", "array", "json", "drop"]))
    key = draw(st.sampled_from(keys))
    if kind == "bytes":
        return kind, draw(st.lists(st.tuples(st.integers(0, 10**7), st.integers(0, 255)),
                                   min_size=1, max_size=8))
    if kind == "truncate":
        return kind, draw(st.floats(0.0, 0.999))
    if kind == "array":
        return kind, (key, draw(st.sampled_from(["nan", "inf", "shape", "dtype", "empty",
                                                  "negative", "huge"])))
    if kind == "json":
        entry = draw(st.sampled_from(sorted(JSON_FIELDS)))
        return kind, (entry, draw(st.sampled_from(JSON_FIELDS[entry])), draw(JSON_ODD))
    return kind, key


def _apply(kind, arg, data: bytes, arrays: dict, path: Path) -> None:
    if kind == "bytes":
        raw = bytearray(data)
        for pos, byte in arg:
            raw[pos % len(raw)] = byte
        path.write_bytes(bytes(raw))
        return
    if kind == "truncate":
        path.write_bytes(data[:int(len(data) * arg)])
        return
    arrays = dict(arrays)
    if kind == "array":
        key, how = arg
        a = arrays[key]
        if how in ("nan", "inf", "negative", "huge") and a.dtype.kind == "f" and a.size:
            a = a.copy()
            a.flat[0] = {"nan": np.nan, "inf": np.inf, "negative": -1.0, "huge": 1e308}[how]
        elif how == "shape":
            a = np.zeros((3, 5, 7))
        elif how == "dtype":
            a = a.astype(np.int8) if a.dtype.kind != "U" else np.zeros(3)
        elif how == "empty":
            a = np.zeros((0,))
        arrays[key] = a
    elif kind == "json":
        key, field, value = arg
        try:
            doc = json.loads(str(arrays[key][()]))
        except (KeyError, ValueError):
            doc = {}
        if isinstance(doc, dict):
            doc[field] = value
        else:
            doc = value
        arrays[key] = np.array(json.dumps(doc))
    else:
        arrays.pop(arg, None)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


@FUZZ
@given(data=st.data())
def test_fuzzed_checkpoints_load_and_act_or_raise_checkpoint_error(tmp_path, checkpoint_bytes,
                                                                    data):
    from camp_mujoco.agents import CheckpointError
    from camp_mujoco.experiments.training import load_checkpoint

    arrays = _arrays(checkpoint_bytes, tmp_path)
    kind, arg = data.draw(checkpoint_mutations(sorted(arrays)))
    path = tmp_path / "agent.npz"
    _apply(kind, arg, checkpoint_bytes, arrays, path)
    with _Peak() as peak:
        try:
            agent, _ = load_checkpoint(path)
        except CheckpointError as exc:
            assert str(path) in str(exc) and "\n" not in str(exc), exc
            event(f"CheckpointError after {kind}")
        else:
            event(f"loaded after {kind}")
            for obs in ([1.0, 1.0], [20.0, 30.0], [39.0, 2.0]):
                action = agent.greedy_action(np.array(obs))
                assert 0 <= int(action) < 8
    assert peak.bytes < MEMORY_BOUND, peak.bytes
