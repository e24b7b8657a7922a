"""Exceptions and small validators shared by the agents package.

Every check raises an exception that names the offending field and value, so a bad entry in
a TOML sweep file is found from the message alone.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "AgentConfigError",
    "CheckpointError",
    "ObservationError",
    "check_in_unit_interval",
    "check_positive",
    "check_nonnegative",
    "check_int",
    "check_bool",
]


class AgentConfigError(ValueError):
    """A hyperparameter of an agent, quantizer or divergence is invalid."""


class ObservationError(ValueError):
    """An observation has the wrong shape or contains NaN / inf."""


class CheckpointError(ValueError):
    """A checkpoint file is missing, unreadable, corrupt or of the wrong kind."""


def _is_real(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def check_in_unit_interval(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float if it lies in (0, 1] (or [0, 1] with ``allow_zero``)."""
    if not _is_real(value) or not math.isfinite(float(value)):
        raise AgentConfigError(f"{name} must be a finite real number, got {value!r}")
    v = float(value)
    lo_ok = v >= 0.0 if allow_zero else v > 0.0
    if not (lo_ok and v <= 1.0):
        interval = "[0, 1]" if allow_zero else "(0, 1]"
        raise AgentConfigError(f"{name} must lie in {interval}, got {value!r}")
    return v


def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as float if it is finite and > 0."""
    if not _is_real(value) or not math.isfinite(float(value)) or float(value) <= 0.0:
        raise AgentConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def check_nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as float if it is finite and >= 0."""
    if not _is_real(value) or not math.isfinite(float(value)) or float(value) < 0.0:
        raise AgentConfigError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def check_bool(name: str, value: Any) -> bool:
    """Return ``value`` as bool if it is a Python or numpy bool (not 0 / 1 or a string)."""
    if not isinstance(value, (bool, np.bool_)):
        raise AgentConfigError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def check_int(name: str, value: Any, *, minimum: int) -> int:
    """Return ``value`` as int if it is an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < minimum:
        raise AgentConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)
