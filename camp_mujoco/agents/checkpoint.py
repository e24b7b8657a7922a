"""Atomic, pickle-free .npz checkpoints.

``save_npz`` writes to a temporary file in the target directory and ``os.replace``s it, so a
crash never leaves a half-written checkpoint. ``load_npz`` reads with ``allow_pickle=False``
and turns every failure (missing file, not a zip, truncated, object arrays) into a
``CheckpointError`` naming the file. JSON documents travel as 0-d unicode arrays.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from pathlib import Path

import numpy as np

from camp_mujoco.files.atomic import atomic_path
from camp_mujoco.files.npz import npz_problem

from .errors import CheckpointError

__all__ = ["save_npz", "load_npz", "json_array", "read_json", "rng_to_json", "rng_from_json",
           "check_agent_arrays", "BIT_GENERATORS"]

#: Bit generators a checkpoint may name (numpy's own; anything else is refused before use).
BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")


def json_array(obj) -> np.ndarray:
    """A JSON document as a 0-d unicode array (storable without pickle)."""
    return np.array(json.dumps(obj, sort_keys=True))


def read_json(arrays: dict[str, np.ndarray], key: str, path: str | os.PathLike) -> object:
    try:
        return json.loads(str(arrays[key][()]))
    except KeyError:
        raise CheckpointError(f"{path}: checkpoint has no entry {key!r}") from None
    except (json.JSONDecodeError, TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}: entry {key!r} is not valid JSON ({exc})") from None


def rng_to_json(rng: np.random.Generator) -> dict:
    """The bit generator's state (PCG64 state integers are exact in JSON)."""
    return rng.bit_generator.state


def rng_from_json(state: dict) -> np.random.Generator:
    """The generator whose bit-generator state is ``state``; ValueError unless ``state``
    names one of `BIT_GENERATORS` with a state numpy accepts."""
    name = state.get("bit_generator") if isinstance(state, dict) else None
    if name not in BIT_GENERATORS:
        raise ValueError(f"rng.bit_generator {name!r} is not one of {BIT_GENERATORS}")
    bitgen = getattr(np.random, name)()
    try:
        bitgen.state = state
    except (TypeError, KeyError, OverflowError) as exc:
        raise ValueError(f"rng state of {name} rejected ({type(exc).__name__}: {exc})") from None
    return np.random.Generator(bitgen)


def check_agent_arrays(arrays: dict[str, np.ndarray], path: str | os.PathLike) -> None:
    """Raise ``CheckpointError`` naming ``path`` and the entry unless the agent's numbers are
    usable: every float array finite (Q-table, visit counts, codevectors, buffers), visit
    counts >= 0, counters with epsilon in [0, 1], alpha in [0, 1], vq_step >= 0 (all finite)
    and non-negative integer episodes / steps, and RNG states of a known bit generator."""
    for key, value in arrays.items():
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            raise CheckpointError(f"{path}: entry {key!r} holds NaN or inf")
    if "visit_counts" in arrays and (arrays["visit_counts"] < 0).any():
        raise CheckpointError(f"{path}: entry 'visit_counts' holds negative counts")
    counters = read_json(arrays, "counters", path)
    if not isinstance(counters, dict):
        raise CheckpointError(f"{path}: entry 'counters' must be a JSON object")
    for key, lo, hi in (("epsilon", 0.0, 1.0), ("alpha", 0.0, 1.0), ("vq_step", 0.0, math.inf)):
        value = counters.get(key)
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value) or not lo <= value <= hi):
            raise CheckpointError(f"{path}: counters.{key} = {value!r}: must be a finite number "
                                  f"in [{lo:g}, {hi:g}]")
    for key in ("episodes", "steps"):
        value = counters.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise CheckpointError(f"{path}: counters.{key} = {value!r}: must be an integer >= 0")
    for key in ("rng", "quantizer_rng"):
        state = read_json(arrays, key, path)
        name = state.get("bit_generator") if isinstance(state, dict) else None
        if name not in BIT_GENERATORS:
            raise CheckpointError(f"{path}: {key}.bit_generator = {name!r}: must be one of "
                                  f"{BIT_GENERATORS}")


def save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``arrays`` to ``path`` (.npz, uncompressed) atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    return path


def load_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read every array of an .npz file into memory, without pickle."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint file not found")
    problem = npz_problem(path)
    if problem:
        raise CheckpointError(f"{path}: unreadable checkpoint: {problem}")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise CheckpointError(f"{path}: not a readable .npz checkpoint ({type(exc).__name__}: {exc})") from None
