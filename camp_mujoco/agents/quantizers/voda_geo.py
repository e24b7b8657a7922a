"""Value-aware ODA with geodesic cells (``voda_geo``): voda's codebook, cells that do not
cross shelves.

The codebook is learnt exactly as ``voda``'s (`ValueAwareODAQuantizer`: ODA's annealing,
then novelty growth), from the same reports: voda's ``observe_td`` is told each state's
Euclidean cell, whatever cell the agent used, so novelty growth still places a codevector
only at a state farther than the radius from every codevector. Only the agent's
assignment changes, and only once annealing is done: a state's cell is the codevector
nearest to it along the explored ground (`GeodesicCells`), so the states on the two sides
of a rack get different cells, Q rows and greedy headings. During annealing, and in bins
the robot has not visited, the assignment is voda's (the Euclidean nearest).

Measured on the tuning seeds (``benchmarks/results/grid_vs_oda_2000ep/tuning.md``,
candidates 35-36): not adopted. Routes on the aisle halls are longer than voda's, and
greedy cycles in open ground lose thesis and three_cell starts.

The labels are recomputed whenever the codebook has changed since the last labelling
(growth, loop splits, relaxation) and, when new ground has been seen, every
``geodesic_every`` reported transitions. The explored ground of this quantizer is its own
(``geodesic_bin``, checkpoint arrays ``geo_n`` / ``geo_s``), apart from the relaxation's.
"""

from __future__ import annotations

import numpy as np

from ..errors import AgentConfigError, check_int, check_positive
from .geodesic import GeodesicCells
from .ground import ExploredGround, state_box
from .voda import ValueAwareODAQuantizer

__all__ = ["GeodesicVODAQuantizer"]


class GeodesicVODAQuantizer(ValueAwareODAQuantizer):
    """``voda`` whose cells are geodesic over the explored ground (module docstring).

    Parameters: every ``ValueAwareODAQuantizer`` parameter, plus

    geodesic_bin : float > 0    bin width of the explored ground [state units] (default 1.0;
                                at least one decision's step, so that consecutive states
                                fall in adjacent bins)
    geodesic_every : int >= 1   reported transitions between relabellings when new ground
                                was seen (default 100)
    """

    name = "voda_geo"

    def __init__(self, dim, *, geodesic_bin=1.0, geodesic_every=100, **voda_params):
        super().__init__(dim, **voda_params)
        self.geodesic_bin = check_positive("geodesic_bin", geodesic_bin)
        self.geodesic_every = check_int("geodesic_every", geodesic_every, minimum=1)
        self._cells: GeodesicCells | None = None  # built by bind()
        self._labelled_mu: np.ndarray | None = None  # the codebook the labels are for
        self._since_label, self._new_ground = 0, False

    def bind(self, n_actions: int, low=None, high=None) -> None:
        """voda's ``bind``, and the explored ground over the state box [low, high]."""
        super().bind(n_actions, low, high)
        lo, hi = state_box("voda_geo", self.dim, low, high)
        if self._cells is None or not self._cells.ground.covers(lo, hi):
            self._cells = GeodesicCells(ExploredGround(lo, hi, self.geodesic_bin, "geodesic_bin", key="geo"))
            self._labelled_mu = None

    # ------------------------------------------------------------------ assignment
    def _current_cells(self) -> GeodesicCells | None:
        """The geodesic labels, recomputed when stale (module docstring); None while
        annealing or before ``bind``."""
        cells = self._cells
        if cells is None or not self.done:
            return None
        changed = (self._labelled_mu is None or self._labelled_mu.shape != self.mu.shape
                   or not np.array_equal(self._labelled_mu, self.mu))
        if changed or (self._new_ground and self._since_label >= self.geodesic_every):
            cells.relabel(self.mu)
            self._labelled_mu = self.mu.copy()
            self._since_label, self._new_ground = 0, False
        return cells

    def _assign_one(self, x: np.ndarray) -> int:
        cells = self._current_cells()
        label = -1 if cells is None else int(cells.labels_of(x[None, :])[0])
        return label if label >= 0 else super()._assign_one(x)

    def _assign_many(self, x: np.ndarray) -> np.ndarray:
        cells = self._current_cells()
        if cells is None:
            return super()._assign_many(x)
        label = cells.labels_of(x)
        unvisited = label < 0
        if unvisited.any():  # voda's Euclidean cell
            label[unvisited] = super()._assign_many(x[unvisited])
        return label

    # ------------------------------------------------------------------ learning
    def _record(self, X: np.ndarray) -> None:
        if self._cells is None:
            raise AgentConfigError("voda_geo: bind(n_actions, low, high) must be called first (the agent does)")
        ground = self._cells.ground
        self._since_label += X.shape[0]
        self._new_ground = self._new_ground or bool((ground.count[ground.bins(X)] == 0).any())
        ground.add(X)

    def observe_td(self, x: np.ndarray, k: int, a: int, td: float) -> None:
        """voda's ``observe_td`` with the Euclidean cell of x in place of the agent's ``k``
        (voda's novelty test and statistics are Euclidean), and the explored ground."""
        x = np.asarray(x, dtype=float)
        super().observe_td(x, super()._assign_one(x), a, td)
        self._record(x[None, :])

    def observe_td_batch(self, X: np.ndarray, k: np.ndarray, a: np.ndarray, td: np.ndarray) -> None:
        """``observe_td`` for B transitions (states X (B, d))."""
        X = np.asarray(X, dtype=float).reshape(-1, self.dim)
        super().observe_td_batch(X, super()._assign_many(X), a, td)
        self._record(X)

    # ------------------------------------------------------------------ persistence
    def get_params(self) -> dict:
        params = super().get_params()
        params.update(geodesic_bin=self.geodesic_bin, geodesic_every=self.geodesic_every)
        return params

    def get_state(self):
        state = super().get_state()
        if self._cells is not None:
            state.update(self._cells.ground.get_state())
            state["geo_labels"] = self._cells.labels.copy()
        state["geo_labelled_mu"] = (np.zeros((0, self.dim)) if self._labelled_mu is None
                                    else self._labelled_mu.copy())
        state["geo_labelled"] = np.array(self._labelled_mu is not None)
        state["geo_since"] = np.array(self._since_label)
        state["geo_new"] = np.array(self._new_ground)
        return state

    def set_state(self, state):
        super().set_state(state)
        self._since_label = int(np.asarray(state.get("geo_since", 0)).item())
        self._new_ground = bool(np.asarray(state.get("geo_new", False)).item())
        labelled = bool(np.asarray(state.get("geo_labelled", False)).item())
        mu = np.asarray(state.get("geo_labelled_mu", np.zeros((0, self.dim))), dtype=float)
        if labelled and (mu.ndim != 2 or mu.shape[1] != self.dim):
            raise AgentConfigError(f"voda_geo state: geo_labelled_mu has shape {mu.shape}, expected (K, {self.dim})")
        self._labelled_mu = mu.copy() if labelled else None
        if self._cells is not None:
            self._cells.ground.set_state(state, "voda_geo")
            labels = np.asarray(state.get("geo_labels", np.full(self._cells.labels.shape, -1)))
            if labels.shape != self._cells.labels.shape or (labels >= max(len(mu), 1)).any() or (labels < -1).any():
                raise AgentConfigError(f"voda_geo state: geo_labels has shape {labels.shape} or values "
                                       f"outside [-1, {len(mu)}), expected shape {self._cells.labels.shape}")
            self._cells.labels = labels.astype(np.intp)
