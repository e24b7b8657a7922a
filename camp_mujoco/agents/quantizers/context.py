"""A quantizer of the continuous entries of a state, times a discrete context entry.

The CampNav state the thesis quantizes is the position. The link's own state, which cell
serves the robot (and so whether crossing a boundary hands over), is hidden from it: two
visits to one position with different serving cells share a Q row, although their
handover costs differ. ``ContextQuantizer`` keeps any quantizer (the base: grid, ODA,
voda, ...) on the continuous entries and gives each codevector one Q row per value of a
discrete entry of the state (with ``env.kwargs.observe_radio = true``: the serving cell,
entry 3 of ``(x, y, serving RSRP, serving cell)``; the RSRP entry is ignored).

Index of a state x with base codevector j and context c: ``j * C + c`` (C contexts), so the
Q table has ``K_base * C`` rows and a base codevector's C rows are adjacent. The base
quantizer's structural events are replayed on every context's row (``expand_events``), with
the rules of `camp_mujoco.agents.quantizers.base` per row. Value-aware bases (voda) are told
each TD error at the base index ``k // C`` (their statistics pool the contexts); loop splits
go to the base as well.
"""

from __future__ import annotations

import inspect

import numpy as np

from ..errors import AgentConfigError, ObservationError, check_int
from .base import Event, Grow, Merge, Prune, Quantizer, Split

__all__ = ["ContextQuantizer", "expand_events"]


def expand_events(events: list[Event], n_contexts: int) -> list[Event]:
    """The events of a base quantizer (indices of base codevectors) as events on the rows
    ``j * C + c`` of a table with ``C = n_contexts`` rows per codevector, in an order in
    which every index is valid when its event happens (the rules of `apply_events`)."""
    C = n_contexts
    out: list[Event] = []
    for ev in events:
        if isinstance(ev, (Split, Grow)):  # the child is appended: its rows go last, in order
            out += [type(ev)(ev.parent * C + c, ev.child * C + c) for c in range(C)]
        elif isinstance(ev, Merge):
            # remove the highest row first, so the removed codevector's lower rows keep their
            # index; a keep above the removed one moves down by one per row removed so far
            for step, c in enumerate(reversed(range(C))):
                shift = step if ev.keep > ev.removed else 0
                out.append(Merge(ev.keep * C + c - shift, ev.removed * C + c))
        elif isinstance(ev, Prune):
            out += [Prune(ev.removed * C + c) for c in reversed(range(C))]
        else:  # pragma: no cover - defensive
            raise TypeError(f"unknown event {ev!r}")
    return out


class ContextQuantizer(Quantizer):
    """Quantizer ``base`` on the continuous entries of a state, one index per (codevector,
    value of the discrete entry ``context_entry``).

    Parameters
    ----------
    dim : int                     state dimension d (all entries)
    base : str                    the quantizer of the continuous entries (a `QUANTIZERS` name)
    n_contexts : int | "auto"     values of the context entry, 0 .. C - 1; "auto": read from
                                  the state box's upper bound (``high + 1``) when the agent
                                  binds the quantizer
    context_entry : int           index of the context entry in the state (negative from the end)
    ignore : list[int]            further entries neither quantized nor used (e.g. the serving
                                  RSRP of ``observe_radio``)
    base_params : dict            keyword arguments of the base quantizer (its ``dim`` is the
                                  number of continuous entries, set here)
    seed : int                    seed of the base quantizer (the agent reseeds it)

    The context entry of every state must be an integer in [0, C); anything else raises
    ``ObservationError`` (a normalised or continuous entry is not a context).
    """

    name = "context"

    def __init__(self, dim, base="voda", n_contexts="auto", context_entry=-1, ignore=(),
                 base_params=None, seed=0):
        super().__init__(dim, seed)
        from . import QUANTIZERS, make_quantizer  # the registry imports this module

        if base not in QUANTIZERS or base == self.name:
            raise AgentConfigError(f"context: unknown base quantizer {base!r}; choose one of "
                                   f"{sorted(set(QUANTIZERS) - {self.name})}")
        entry = check_int("context_entry", context_entry, minimum=-self.dim)
        if entry >= self.dim:
            raise AgentConfigError(f"context_entry must be in [-{self.dim}, {self.dim}), got "
                                   f"{context_entry!r}")
        self.context_entry = entry % self.dim
        ignored = []
        for i in ignore:
            j = check_int("ignore", i, minimum=-self.dim)
            if j >= self.dim or j % self.dim == self.context_entry:
                raise AgentConfigError(f"ignore: entry {i!r} is not a continuous entry of a "
                                       f"{self.dim}-dimensional state")
            ignored.append(j % self.dim)
        self.ignore = sorted(set(ignored))
        self.keep = np.array([i for i in range(self.dim)
                              if i != self.context_entry and i not in self.ignore], dtype=np.intp)
        if not self.keep.size:
            raise AgentConfigError("context: no continuous entry is left to quantize")
        if n_contexts == "auto":
            self.n_contexts = None
        else:
            self.n_contexts = check_int("n_contexts", n_contexts, minimum=1)
        if not isinstance(base_params or {}, dict):
            raise AgentConfigError(f"base_params must be a table, got {base_params!r}")
        params = dict(base_params or {})
        cls = QUANTIZERS[base]
        if "dim" in inspect.signature(cls.__init__).parameters:
            params.setdefault("dim", int(self.keep.size))
        if "seed" in params:
            raise AgentConfigError("base_params: the seed is the context quantizer's own")
        self.base = make_quantizer(base, seed=seed, **params)
        if self.base.dim != self.keep.size:
            raise AgentConfigError(f"context: base quantizer {base!r} has dimension "
                                   f"{self.base.dim}, the state has {self.keep.size} "
                                   "continuous entries")
        self.rng = self.base.rng
        # optional parts of the base's interface, offered only when the base has them
        if hasattr(self.base, "split_at"):
            self.split_at = self._split_at
        if hasattr(self.base, "update_batch"):
            self.update_batch = self._update_batch
        if hasattr(self.base, "observe_td_batch"):
            self.observe_td_batch = self._observe_td_batch

    # ------------------------------------------------------------------ sizes
    @property
    def contexts(self) -> int:
        if self.n_contexts is None:
            raise AgentConfigError("context: n_contexts='auto' is resolved by bind(), which "
                                   "the agent calls; bind the quantizer before using it")
        return self.n_contexts

    @property
    def K(self) -> int:
        return self.base.K * self.contexts

    @property
    def initial_K(self) -> int:
        return self.base.initial_K * self.contexts

    @property
    def codevectors(self) -> np.ndarray:
        """(K, d_base + 1): each base codevector once per context, the context appended."""
        C = self.contexts
        mu = self.base.codevectors
        return np.column_stack([np.repeat(mu, C, axis=0), np.tile(np.arange(C), len(mu))])

    def set_rng(self, rng: np.random.Generator) -> None:
        self.base.set_rng(rng)
        self.rng = rng

    # ------------------------------------------------------------------ binding
    def bind(self, n_actions: int, low=None, high=None) -> None:
        """Called by the agent: resolve ``n_contexts="auto"`` and check the context entry's
        bounds against C from the state box, then bind the base (if it binds) to the box of
        the continuous entries."""
        lo = None if low is None else np.asarray(low, dtype=float)
        hi = None if high is None else np.asarray(high, dtype=float)
        e = self.context_entry
        if hi is not None and hi.shape == (self.dim,) and np.isfinite(hi[e]):
            top = float(hi[e])
            if self.n_contexts is None:
                if top < 0 or top != int(top):
                    raise AgentConfigError(f"context: the state box's bound {top!r} of entry {e} "
                                           "is not a context count - 1")
                self.n_contexts = int(top) + 1
            elif top > self.n_contexts - 1:
                raise AgentConfigError(f"context: n_contexts = {self.n_contexts} but entry {e} "
                                       f"of the state box reaches {top!r}")
        if self.n_contexts is None:
            raise AgentConfigError("context: n_contexts='auto' needs a bounded state box (the "
                                   "context entry's upper bound)")
        if hasattr(self.base, "bind"):
            self.base.bind(n_actions, None if lo is None else lo[self.keep],
                           None if hi is None else hi[self.keep])

    # ------------------------------------------------------------------ helpers
    def _context(self, c) -> np.ndarray:
        c = np.asarray(c)
        ci = c.astype(np.intp)
        if not (np.all(ci == c) and ci.min() >= 0 and ci.max() < self.contexts):
            bad = c[(ci != c) | (ci < 0) | (ci >= self.contexts)] if c.ndim else c
            raise ObservationError(f"context: entry {self.context_entry} must be an integer in "
                                   f"[0, {self.contexts}), got {np.atleast_1d(bad)[:5].tolist()}")
        return ci

    # ------------------------------------------------------------------ API
    def _assign_one(self, x: np.ndarray) -> int:
        c = int(self._context(x[self.context_entry]))
        return self.base._assign_one(x[self.keep]) * self.contexts + c

    def _assign_many(self, x: np.ndarray) -> np.ndarray:
        c = self._context(x[:, self.context_entry])
        return self.base._assign_many(x[:, self.keep]) * self.contexts + c

    def update(self, x: np.ndarray, step_size: float | None = None) -> list[Event]:
        x = self._check_x(x)
        return expand_events(self.base.update(x[..., self.keep], step_size=step_size),
                             self.contexts)

    def _update_batch(self, X: np.ndarray, step_size: float | None = None) -> list[Event]:
        X = self._check_x(X)
        return expand_events(self.base.update_batch(X[..., self.keep], step_size=step_size),
                             self.contexts)

    def observe_td(self, x: np.ndarray, k: int, a: int, td: float) -> None:
        """A value-aware base is told the TD error at its own codevector ``k // C``."""
        if hasattr(self.base, "observe_td"):
            self.base.observe_td(x[self.keep], k // self.contexts, a, td)

    def _observe_td_batch(self, X, k, a, td) -> None:
        self.base.observe_td_batch(np.asarray(X)[:, self.keep],
                                   np.asarray(k) // self.contexts, a, td)

    @property
    def frozen(self) -> bool:
        """The base's ``frozen`` (True for a base that does not say)."""
        return bool(getattr(self.base, "frozen", True))

    def _split_at(self, X: np.ndarray) -> list[Event]:
        X = np.asarray(X, dtype=float).reshape(-1, self.dim)
        return expand_events(self.base.split_at(X[:, self.keep]), self.contexts)

    # ------------------------------------------------------------------ persistence
    def get_params(self) -> dict:
        base_params = {k: v for k, v in self.base.get_params().items() if k != "dim"}
        return {"dim": self.dim, "base": self.base.name, "n_contexts": self.n_contexts or "auto",
                "context_entry": self.context_entry, "ignore": list(self.ignore),
                "base_params": base_params}

    def get_state(self) -> dict[str, np.ndarray]:
        return {f"base/{k}": v for k, v in self.base.get_state().items()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.base.set_state({k[len("base/"):]: v for k, v in state.items()
                             if k.startswith("base/")})
