"""Quantizers (state aggregation) for the hybrid Q-learning agent, and a factory by name."""

from __future__ import annotations

import inspect

from ..errors import AgentConfigError
from .base import Event, Grow, Merge, Prune, Quantizer, Split, apply_events
from .context import ContextQuantizer, expand_events
from .grid import GridQuantizer, grid_points
from .kdtree import KDTreeQuantizer
from .oda import ODAQuantizer
from .svq import SOMQuantizer, SVQQuantizer
from .voda import ValueAwareODAQuantizer

__all__ = [
    "Quantizer", "ContextQuantizer", "GridQuantizer", "SVQQuantizer", "SOMQuantizer", "ODAQuantizer", "ValueAwareODAQuantizer",
    "KDTreeQuantizer",
    "Split", "Merge", "Prune", "Grow", "Event", "apply_events", "expand_events", "grid_points", "make_quantizer",
    "QUANTIZERS",
]

QUANTIZERS: dict[str, type[Quantizer]] = {
    "grid": GridQuantizer,
    "svq": SVQQuantizer,
    "som": SOMQuantizer,
    "oda": ODAQuantizer,
    "voda": ValueAwareODAQuantizer,
    "kdtree": KDTreeQuantizer,
    "context": ContextQuantizer,
}


def make_quantizer(name: str, **params) -> Quantizer:
    """Build a quantizer by name ("grid", "svq", "som", "oda", "voda", "kdtree", "context") from keyword
    parameters.

    Unknown names and unknown parameter names raise ``AgentConfigError`` listing the valid
    ones (a TOML typo must not be swallowed).
    """
    if name not in QUANTIZERS:
        raise AgentConfigError(f"unknown quantizer {name!r}; choose one of {sorted(QUANTIZERS)}")
    cls = QUANTIZERS[name]
    valid = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise AgentConfigError(f"unknown parameter(s) {unknown} for quantizer {name!r}; valid: {valid}")
    try:
        return cls(**params)
    except TypeError as exc:  # e.g. a required parameter missing
        raise AgentConfigError(f"quantizer {name!r}: {exc}") from None
