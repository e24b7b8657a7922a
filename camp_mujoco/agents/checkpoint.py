"""Atomic, pickle-free .npz checkpoints.

``save_npz`` writes to a temporary file in the target directory and ``os.replace``s it, so a
crash never leaves a half-written checkpoint. ``load_npz`` reads with ``allow_pickle=False``
and turns every failure (missing file, not a zip, truncated, object arrays) into a
``CheckpointError`` naming the file. JSON documents travel as 0-d unicode arrays.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from camp_mujoco.io.atomic import atomic_path

from .errors import CheckpointError

__all__ = ["save_npz", "load_npz", "json_array", "read_json", "rng_to_json", "rng_from_json"]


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
    bitgen_cls = getattr(np.random, state["bit_generator"])
    bitgen = bitgen_cls()
    bitgen.state = state
    return np.random.Generator(bitgen)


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
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise CheckpointError(f"{path}: not a readable .npz checkpoint ({type(exc).__name__}: {exc})") from None
