"""Uniform grid ("ad hoc") discretisation: fixed codevectors, no updates.

``jitter > 0`` moves every cell centre by a uniform draw of up to ``jitter / 2`` cell widths
per dimension and assigns states to the nearest moved centre: the Voronoi cells of a
perturbed lattice, with the grid's K and density but boundaries that are neither straight
nor aligned with the axes. It is a control, not a method: against the plain grid it
measures what the cells' shape alone is worth, apart from where an adaptive quantizer puts
its codevectors. Measured at K = 121 on the six shipped halls (2000 episodes, 10 seeds,
``benchmarks/results/grid_vs_oda_2000ep/README.md``, session 15): level with the square grid
on every one (jitter 0.5). ``jitter_metric = "chebyshev"`` assigns to the nearest moved
centre in the max norm instead: cells whose sides run along the axes and the diagonals,
the robot's eight headings (a second control, for the orientation of the boundaries).
"""

from __future__ import annotations

import numpy as np

from ..errors import AgentConfigError, check_int, check_nonnegative
from .base import Event, Quantizer

__all__ = ["GridQuantizer", "grid_points"]


def _as_vector(name: str, value, dim: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,) or not np.all(np.isfinite(arr)):
        raise AgentConfigError(f"{name} must be a finite scalar or length-{dim} sequence, got {value!r}")
    return arr


def _validate_box(low, high, bins, dim=None):
    dim = max(np.size(low), np.size(high), np.size(bins)) if dim is None else dim
    low = _as_vector("low", low, dim)
    high = _as_vector("high", high, dim)
    if np.any(high <= low):
        raise AgentConfigError(f"high must exceed low in every dimension, got low={low.tolist()}, high={high.tolist()}")
    b = np.asarray(bins)
    if b.ndim == 0:
        b = np.full(dim, b)
    if b.shape != (dim,) or not np.issubdtype(b.dtype, np.integer) or np.any(b < 1):
        raise AgentConfigError(f"bins must be an integer >= 1 or {dim} such integers, got {bins!r}")
    return low, high, b.astype(int)


def grid_points(low, high, bins) -> np.ndarray:
    """Centres of a uniform grid, shape (prod(bins), d), C order (last dimension fastest)."""
    low, high, bins = _validate_box(low, high, bins)
    axes = [lo + (np.arange(n) + 0.5) * (hi - lo) / n for lo, hi, n in zip(low, high, bins)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


class GridQuantizer(Quantizer):
    """Uniform bins between ``low`` and ``high`` (state units) with ``bins`` cells per dimension.

    K = prod(bins). A state's index is its cell in C order (last dimension fastest); states
    outside the box fall into the nearest edge cell. ``codevectors`` are the cell centres, so
    ``assign`` equals nearest-centre assignment. ``update`` never changes anything (thesis
    §4.1.2: lines 6-8 of Alg. 1 are skipped).

    ``jitter`` in [0, 1): centre i moves by ``(u_i - 0.5) * jitter`` cell widths per
    dimension, u_i ~ U[0, 1) from ``numpy.random.default_rng(jitter_seed)`` (independent of
    ``seed``, which the agent reseeds), and ``assign`` is then nearest-centre (Voronoi)
    assignment; 0 keeps the exact bins (module docstring). ``jitter_metric``: the distance of
    that assignment, "euclidean" (default) or "chebyshev" (max norm).
    """

    JITTER_METRICS = ("euclidean", "chebyshev")

    name = "grid"

    def __init__(self, low, high, bins, jitter=0.0, jitter_seed=0, jitter_metric="euclidean", seed=0):
        dim = max(np.size(low), np.size(high), np.size(bins))  # scalars broadcast
        super().__init__(dim, seed)
        self.low, self.high, self.bins = _validate_box(low, high, bins, self.dim)
        self.jitter = check_nonnegative("jitter", jitter)
        if self.jitter >= 1.0:
            raise AgentConfigError(f"jitter must lie in [0, 1) [cell widths], got {jitter!r}")
        self.jitter_seed = check_int("jitter_seed", jitter_seed, minimum=0)
        if jitter_metric not in self.JITTER_METRICS:
            raise AgentConfigError(f"jitter_metric must be one of {self.JITTER_METRICS}, got {jitter_metric!r}")
        self.jitter_metric = jitter_metric
        self.mu = grid_points(self.low, self.high, self.bins)
        if self.jitter:
            u = np.random.default_rng(self.jitter_seed).random(self.mu.shape)
            width = (self.high - self.low) / self.bins
            self.mu += (u - 0.5) * self.jitter * width
        self._inv_width = self.bins / (self.high - self.low)
        self._strides = np.array([int(np.prod(self.bins[i + 1:])) for i in range(self.dim)])

    def _cells(self, x):
        cell = np.floor((x - self.low) * self._inv_width).astype(int)
        return np.clip(cell, 0, self.bins - 1) @ self._strides

    def _assign_one(self, x):
        if not self.jitter:
            return int(self._cells(x))
        if self.jitter_metric == "chebyshev":
            return int(self._assign_many(x[None, :])[0])
        return super()._assign_one(x)

    def _assign_many(self, x):
        if not self.jitter:
            return self._cells(x)
        if self.jitter_metric == "chebyshev":
            return np.abs(x[:, None, :] - self.mu).max(axis=2).argmin(axis=1)
        return super()._assign_many(x)

    def update(self, x, step_size=None) -> list[Event]:
        self._check_x(x)
        return []

    def get_params(self) -> dict:
        return {"low": self.low.tolist(), "high": self.high.tolist(), "bins": self.bins.tolist(),
                "jitter": self.jitter, "jitter_seed": self.jitter_seed, "jitter_metric": self.jitter_metric}
