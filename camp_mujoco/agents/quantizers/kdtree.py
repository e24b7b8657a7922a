"""A k-d tree of boxes over the explored ground ("kdtree"): axis-aligned cells, grown online.

The partition starts as one cell, the agent's whole state box (K = 1), and grows by
bifurcation: every ``split_every`` reported transitions, each leaf box whose *explored
ground* (`ExploredGround`: the visited states binned at ``ground_bin``, each bin once,
however often visited) exceeds ``split_area`` is cut in half across its longest side, the
leaves with the most ground first, until ``K_max``. A cut is a ``Split`` event: the upper
half is the new cell and copies its parent's Q row, so a split never changes the greedy
policy when it happens, only what the two halves learn afterwards. Boxes whose longest side
is below ``2 min_side`` are not cut. Nothing ever moves or merges: the codebook is the set of
box centres, and a state belongs to the box that contains it (states outside the root box
to the nearest edge box). With ``max_area``, a box the robot has entered at all is also cut
while its volume exceeds it, so no explored box stays coarser than that however rarely it
is visited (the frontier of the explored ground is where the rack gaps are crossed).

With ``fresh_share`` = f > 0 the new box is the half with less ground, and when it holds
less than f of its parent's ground it gets a fresh Q row (a ``Grow`` event, the agent's
``q_init``) instead of a copy: its parent's row was learnt almost entirely on the other
half, so it knows nothing of this one, as novelty growth's rows know nothing of a region
first reached. Without it the boxes at the edge of the explored ground inherit values
that exploration has already made pessimistic, and the unexplored part of the hall stays
one or two coarse boxes that the greedy policy never enters (candidate 32, ``tuning.md``).

Why boxes: on the reported seeds the 11 x 11 grid loses 3 of 600 evaluation starts and the
same grid with its centres jittered into irregular Voronoi cells (same K, same density)
loses 12, as voda's Voronoi cells lose 11-19 (``benchmarks/results/grid_vs_oda/
discussion.md``, session 16): the lost starts are greedy cycles, and they follow irregular
cells. Why explored ground: the grid spends its cells on shelves and on ground the robot
never reaches; splitting only where the robot has been keeps the budget on reachable
ground, progressively, as exploration reaches it (in the spirit of variable-resolution
discretisation, Munos & Moore 2002, with the split test of the explored area instead of
value disagreement). With ``split_area = "auto"`` a leaf splits once its ground exceeds the
area of one cell of a K_max-cell partition of the box, so a fully explored box would end at
about K_max cells.

Units: state units (metres for CampNav's (x, y)); areas in state units^d. The box comes from
the agent (``bind``), so the observation space must be bounded and not normalised.
"""

from __future__ import annotations

import numpy as np

from ..errors import AgentConfigError, check_int, check_nonnegative, check_positive
from .base import Event, Grow, Quantizer, Split
from .ground import ExploredGround, state_box

__all__ = ["KDTreeQuantizer"]


class KDTreeQuantizer(Quantizer):
    """Axis-aligned boxes split in half where the explored ground is (module docstring).

    dim : int                    state dimension d
    K_max : int >= 1             most boxes (default 121)
    split_area : float | "auto"  explored ground [state units^d] above which a box is cut
                                 ("auto": the box volume / K_max)
    split_every : int >= 1       reported transitions between split checks (default 200)
    ground_bin : float > 0       bin width of the explored ground [state units] (default 0.5)
    min_side : float > 0         boxes whose longest side is below 2 min_side are not cut
                                 [state units] (default 1.0)
    fresh_share : float in [0, 1)  a new half with less than this share of its parent's
                                 ground gets a fresh Q row (default 0: always a copy)
    max_area : float | None      a box with any ground and a volume above this is cut
                                 however little ground it has [state units^d] (None: never)
    """

    name = "kdtree"

    def __init__(self, dim, K_max=121, split_area="auto", split_every=200, ground_bin=0.5,
                 min_side=1.0, fresh_share=0.0, max_area=None, seed=0):
        super().__init__(dim, seed)
        self.K_max = check_int("K_max", K_max, minimum=1)
        if split_area == "auto":
            self.split_area = "auto"
        else:
            self.split_area = check_positive("split_area", split_area)
        self.split_every = check_int("split_every", split_every, minimum=1)
        self.ground_bin = check_positive("ground_bin", ground_bin)
        self.min_side = check_positive("min_side", min_side)
        self.fresh_share = check_nonnegative("fresh_share", fresh_share)
        if self.fresh_share >= 1.0:
            raise AgentConfigError(f"fresh_share must lie in [0, 1), got {fresh_share!r}")
        self.max_area = None if max_area is None else check_positive("max_area", max_area)
        self.lo = np.zeros((0, self.dim))  # lower corners of the boxes (K, d)
        self.hi = np.zeros((0, self.dim))  # upper corners (K, d)
        self._root = (np.zeros(self.dim), np.ones(self.dim))
        self._area = 0.0  # the resolved split_area
        self._ground: ExploredGround | None = None
        self._since_check, self.n_td = 0, 0

    # ------------------------------------------------------------------ set-up
    def bind(self, n_actions: int, low=None, high=None) -> None:
        """Called once by the agent: the state box [low, high] becomes the root box (K = 1)
        unless boxes exist already (a checkpoint), and sizes the explored ground."""
        check_int("n_actions", n_actions, minimum=1)
        lo, hi = state_box("the kdtree quantizer", self.dim, low, high)
        self._root = (lo, hi)
        volume = float(np.prod(hi - lo))
        self._area = volume / self.K_max if self.split_area == "auto" else self.split_area
        if self._ground is None or not self._ground.covers(lo, hi):
            self._ground = ExploredGround(lo, hi, self.ground_bin, "ground_bin")
        if self.K == 0:
            self.lo, self.hi = lo[None, :].copy(), hi[None, :].copy()
            self.mu = 0.5 * (self.lo + self.hi)

    @property
    def initial_K(self) -> int:
        return 1

    def _need_bind(self) -> None:
        if self._ground is None:
            raise AgentConfigError("kdtree: bind(n_actions, low, high) must be called first (the agent does)")

    # ------------------------------------------------------------------ assignment
    def _assign_many(self, x: np.ndarray) -> np.ndarray:
        self._need_bind()
        lo, hi = self._root
        x = np.clip(x, lo, np.nextafter(hi, -np.inf))  # the root box's upper faces belong to it
        inside = ((x[:, None, :] >= self.lo) & (x[:, None, :] < self.hi)).all(axis=2)  # (n, K)
        return inside.argmax(axis=1)

    def _assign_one(self, x: np.ndarray) -> int:
        return int(self._assign_many(x[None, :])[0])

    # ------------------------------------------------------------------ learning
    def observe_td(self, x: np.ndarray, k: int, a: int, td: float) -> None:
        """Record the state ``x`` (d,) of a transition (k, a, td are not used)."""
        self._need_bind()
        self.n_td += 1
        self._since_check += 1
        self._ground.add(np.asarray(x, dtype=float)[None, :])

    def observe_td_batch(self, X: np.ndarray, k: np.ndarray, a: np.ndarray, td: np.ndarray) -> None:
        """``observe_td`` for the states X (B, d) of B transitions."""
        self._need_bind()
        X = np.asarray(X, dtype=float)
        self.n_td += X.shape[0]
        self._since_check += X.shape[0]
        if X.shape[0]:
            self._ground.add(X)

    def update(self, x, step_size=None) -> list[Event]:
        """The split check when due (module docstring); ``x`` and ``step_size`` are not used
        (the ground comes from ``observe_td``). Returns the Split events in order."""
        self._check_x(x)
        if self._since_check < self.split_every:
            return []
        self._since_check = 0
        return self._split_explored()

    def update_batch(self, X, step_size=None) -> list[Event]:
        """``update`` for a batch: one split check when due."""
        return self.update(np.atleast_2d(X), step_size)

    def ground_per_box(self) -> np.ndarray:
        """Explored ground in each box (K,) [state units^d]."""
        self._need_bind()
        pts = self._ground.points()
        if not len(pts):
            return np.zeros(self.K)
        owner = self._assign_many(pts)
        return np.bincount(owner, minlength=self.K) * self._ground.bin_volume

    def _split_explored(self) -> list[Event]:
        if self.K >= self.K_max:
            return []
        area = self.ground_per_box()
        side = (self.hi - self.lo).max(axis=1)
        big = np.zeros(self.K, dtype=bool) if self.max_area is None else \
            (area > 0) & ((self.hi - self.lo).prod(axis=1) > self.max_area)
        due = np.flatnonzero(((area > self._area) | big) & (side >= 2.0 * self.min_side))
        events: list[Event] = []
        pts = self._ground.points() if self.fresh_share > 0 else None
        for parent in due[np.argsort(-area[due], kind="stable")]:
            if self.K >= self.K_max:
                break
            events.append(self._cut(int(parent), pts))
        return events

    def _cut(self, parent: int, pts: np.ndarray | None = None) -> Split | Grow:
        """Halve box ``parent`` across its longest side and append one half: the upper one,
        or with ``fresh_share`` (``pts``: the ground points) the one with less ground, which
        gets a fresh row when its share of the parent's ground is below ``fresh_share``."""
        axis = int(np.argmax(self.hi[parent] - self.lo[parent]))
        middle = 0.5 * (self.lo[parent, axis] + self.hi[parent, axis])
        new_is_upper, share = True, 1.0
        if pts is not None:
            mine = ((pts >= self.lo[parent]) & (pts < self.hi[parent])).all(axis=1)
            upper = float((pts[mine, axis] >= middle).sum())
            total = float(mine.sum())
            new_is_upper = upper <= total - upper
            share = (upper if new_is_upper else total - upper) / max(total, 1.0)
        lo, hi = self.lo[parent].copy(), self.hi[parent].copy()
        if new_is_upper:
            lo[axis] = middle
            self.hi[parent, axis] = middle
        else:
            hi[axis] = middle
            self.lo[parent, axis] = middle
        self.lo = np.vstack([self.lo, lo[None, :]])
        self.hi = np.vstack([self.hi, hi[None, :]])
        self.mu = 0.5 * (self.lo + self.hi)
        event = Grow if share < self.fresh_share else Split
        return event(parent, self.K - 1)

    # ------------------------------------------------------------------ persistence
    def get_params(self) -> dict:
        return {"dim": self.dim, "K_max": self.K_max, "split_area": self.split_area,
                "split_every": self.split_every, "ground_bin": self.ground_bin, "min_side": self.min_side,
                "fresh_share": self.fresh_share, "max_area": self.max_area}

    def get_state(self) -> dict[str, np.ndarray]:
        state = {"mu": self.mu.copy(), "lo": self.lo.copy(), "hi": self.hi.copy(),
                 "since_check": np.array(self._since_check), "n_td": np.array(self.n_td)}
        if self._ground is not None:
            state.update(self._ground.get_state())
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        lo, hi = (np.asarray(state[k], dtype=float) for k in ("lo", "hi"))
        if lo.ndim != 2 or lo.shape[1] != self.dim or hi.shape != lo.shape or not len(lo) \
                or len(lo) > self.K_max or not (np.isfinite(lo).all() and np.isfinite(hi).all()) \
                or not (hi > lo).all():
            raise AgentConfigError(f"kdtree state: lo / hi must be 1 to K_max={self.K_max} boxes (K, {self.dim}) "
                                   f"with hi > lo, got shapes {lo.shape} / {hi.shape}")
        self.lo, self.hi = lo.copy(), hi.copy()
        self.mu = 0.5 * (self.lo + self.hi)
        self._since_check = int(np.asarray(state["since_check"]).item())
        self.n_td = int(np.asarray(state["n_td"]).item())
        if self._ground is not None:
            self._ground.set_state(state, "kdtree")
