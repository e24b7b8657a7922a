"""The quantizer interface and the structural events the Q-table follows.

A quantizer maps states x (d,) to codevector indices in [0, K). ``update`` is the slow
timescale of the hybrid algorithm; it may change K and then returns a list of events, in
the order they happened, each with indices valid at the moment it happened:

* ``Split(parent, child)``: codevector ``child`` (always ``== K`` before the event, i.e.
  appended) was created from ``parent``. Q rule: the child's Q row is a copy of the parent's;
  the parent's visit counts are halved and the child gets the other half (the same way ODA
  halves rho between the two).
* ``Merge(keep, removed)``: ``removed`` was folded into ``keep``; rows after ``removed`` shift
  down by one. Q rule, per action a: ``Q[keep, a] = (n_k Q[keep, a] + n_r Q[removed, a]) /
  (n_k + n_r)`` with n the visit counts of (row, a) (plain mean when both are 0); the visit
  counts add.
* ``Prune(removed)``: a starved codevector was deleted; its row is dropped, later rows shift.
* ``Grow(parent, child)``: codevector ``child`` (``== K`` before the event) was placed at a
  state far from every codevector (``parent`` was the nearest). Q rule: the child's row is
  ``fresh_value`` (an unexplored region knows nothing of its neighbour's value; with the
  default q_init this is the optimism a grid has in cells it has not visited) and its visit
  counts are 0; the parent's row is unchanged.

``apply_events`` implements these rules for any per-row table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..divergences import SquaredEuclidean
from ..errors import AgentConfigError, ObservationError

__all__ = ["Split", "Merge", "Prune", "Grow", "Event", "Quantizer", "apply_events"]


@dataclass(frozen=True)
class Split:
    parent: int
    child: int


@dataclass(frozen=True)
class Merge:
    keep: int
    removed: int


@dataclass(frozen=True)
class Prune:
    removed: int


@dataclass(frozen=True)
class Grow:
    parent: int
    child: int


Event = Split | Merge | Prune | Grow


def apply_events(
    q_table: np.ndarray, visit_counts: np.ndarray, events: list[Event], fresh_value: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Return new (Q, visit counts), both (K', n_actions), after replaying ``events`` in order
    (``fresh_value``: the Q value of a ``Grow`` child's row)."""
    q = np.array(q_table, dtype=float)
    n = np.array(visit_counts, dtype=float)
    for ev in events:
        if isinstance(ev, Split):
            if ev.child != q.shape[0]:
                raise ValueError(f"split child index {ev.child} must equal current K={q.shape[0]}")
            half = n[ev.parent] / 2.0
            n[ev.parent] = half
            q = np.vstack([q, q[ev.parent]])
            n = np.vstack([n, half])
        elif isinstance(ev, Merge):
            nk, nr = n[ev.keep], n[ev.removed]
            tot = nk + nr
            with np.errstate(invalid="ignore", divide="ignore"):
                weighted = (nk * q[ev.keep] + nr * q[ev.removed]) / tot
            plain = 0.5 * (q[ev.keep] + q[ev.removed])
            q[ev.keep] = np.where(tot > 0, weighted, plain)
            n[ev.keep] = tot
            q = np.delete(q, ev.removed, axis=0)
            n = np.delete(n, ev.removed, axis=0)
        elif isinstance(ev, Prune):
            q = np.delete(q, ev.removed, axis=0)
            n = np.delete(n, ev.removed, axis=0)
        elif isinstance(ev, Grow):
            if ev.child != q.shape[0]:
                raise ValueError(f"grow child index {ev.child} must equal current K={q.shape[0]}")
            q = np.vstack([q, np.full((1, q.shape[1]), float(fresh_value))])
            n = np.vstack([n, np.zeros((1, n.shape[1]))])
        else:  # pragma: no cover - defensive
            raise TypeError(f"unknown event {ev!r}")
    return q, n


class Quantizer:
    """Common machinery: dimension check, batched ``assign``, RNG, state round-trip.

    Subclasses set ``name``, implement ``_codevectors`` storage in ``self.mu`` (K, d) and
    ``update``; ``assign`` uses ``self.divergence`` (squared Euclidean unless overridden).
    """

    name = "base"

    def __init__(self, dim: int, seed: int | np.random.Generator | None = 0):
        if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
            raise AgentConfigError(f"dim must be an integer >= 1, got {dim!r}")
        self.dim = int(dim)
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self.mu = np.zeros((0, self.dim))
        self.divergence = SquaredEuclidean()

    # -- properties ---------------------------------------------------------------------
    @property
    def codevectors(self) -> np.ndarray:
        """Codevectors, shape (K, d), in the (possibly normalised) space the agent feeds in."""
        return self.mu

    @property
    def K(self) -> int:
        return int(self.mu.shape[0])

    @property
    def initial_K(self) -> int:
        """K before any data is seen (the Q-table's initial row count)."""
        return self.K

    def set_rng(self, rng: np.random.Generator) -> None:
        self.rng = rng

    # -- checks -------------------------------------------------------------------------
    def _check_x(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim not in (1, 2) or x.shape[-1] != self.dim:
            raise ObservationError(
                f"{self.name}: states must have shape ({self.dim},) or (n, {self.dim}), got {x.shape}"
            )
        if not np.isfinite(x).all():
            raise ObservationError(f"{self.name}: states contain NaN or inf: {x!r}")
        return x

    # -- API ----------------------------------------------------------------------------
    def assign(self, x: np.ndarray) -> int | np.ndarray:
        """Index of the nearest codevector: int for a state (d,), int array (n,) for (n, d)."""
        x = self._check_x(x)
        return self._assign_one(x) if x.ndim == 1 else self._assign_many(x)

    def _assign_one(self, x: np.ndarray) -> int:
        """``assign`` for one already-validated state (d,), without checks."""
        return int(self.divergence.one_to_many(x, self.mu).argmin())

    def _assign_many(self, x: np.ndarray) -> np.ndarray:
        """``assign`` for validated states (n, d), without checks."""
        return np.argmin(self.divergence.pairwise(x, self.mu), axis=1)

    def update(self, x: np.ndarray, step_size: float | None = None) -> list[Event]:
        """Slow-timescale update with states (d,) or (n, d); returns structural events."""
        raise NotImplementedError

    def get_params(self) -> dict:
        """Constructor keyword arguments (JSON-compatible) that rebuild this quantizer."""
        raise NotImplementedError

    def get_state(self) -> dict[str, np.ndarray]:
        """Learned state as plain arrays (for .npz checkpoints)."""
        return {"mu": self.mu.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        mu = np.asarray(state["mu"], dtype=float)
        if mu.ndim != 2 or mu.shape[1] != self.dim:
            raise AgentConfigError(f"{self.name}: mu must have shape (K, {self.dim}), got {mu.shape}")
        self.mu = mu.copy()
