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
from .voda_geo import GeodesicVODAQuantizer

__all__ = [
    "Quantizer", "ContextQuantizer", "GridQuantizer", "SVQQuantizer", "SOMQuantizer", "ODAQuantizer", "ValueAwareODAQuantizer",
    "GeodesicVODAQuantizer", "KDTreeQuantizer",
    "Split", "Merge", "Prune", "Grow", "Event", "apply_events", "expand_events", "grid_points", "make_quantizer", "quantizer_parameters",
    "QUANTIZERS",
]

QUANTIZERS: dict[str, type[Quantizer]] = {
    "grid": GridQuantizer,
    "svq": SVQQuantizer,
    "som": SOMQuantizer,
    "oda": ODAQuantizer,
    "voda": ValueAwareODAQuantizer,
    "voda_geo": GeodesicVODAQuantizer,
    "kdtree": KDTreeQuantizer,
    "context": ContextQuantizer,
}


def quantizer_parameters(cls: type) -> list[str]:
    """The keyword parameters of ``cls.__init__``, with those of the base class it passes
    ``**kwargs`` on to (``voda_geo`` takes every ``voda`` parameter that way)."""
    names: list[str] = []
    for klass in cls.__mro__:
        params = inspect.signature(klass.__init__).parameters.values()
        names += [p.name for p in params if p.name != "self" and p.name not in names
                  and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            return names
    return names  # pragma: no cover - object.__init__ ends every MRO


def make_quantizer(name: str, **params) -> Quantizer:
    """Build a quantizer by name ("grid", "svq", "som", "oda", "voda", "voda_geo", "kdtree",
    "context") from keyword parameters.

    Unknown names and unknown parameter names raise ``AgentConfigError`` listing the valid
    ones (a TOML typo must not be swallowed).
    """
    if name not in QUANTIZERS:
        raise AgentConfigError(f"unknown quantizer {name!r}; choose one of {sorted(QUANTIZERS)}")
    cls = QUANTIZERS[name]
    valid = quantizer_parameters(cls)
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise AgentConfigError(f"unknown parameter(s) {unknown} for quantizer {name!r}; valid: {valid}")
    try:
        return cls(**params)
    except TypeError as exc:  # e.g. a required parameter missing
        raise AgentConfigError(f"quantizer {name!r}: {exc}") from None
