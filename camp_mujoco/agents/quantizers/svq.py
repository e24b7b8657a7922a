"""Stochastic vector quantization (thesis Alg. 2) and self-organising maps (Alg. 3)."""

from __future__ import annotations

import numpy as np

from ..errors import AgentConfigError, check_in_unit_interval, check_nonnegative, check_int
from .base import Event, Quantizer
from .grid import _validate_box, grid_points

__all__ = ["SVQQuantizer", "SOMQuantizer", "initial_codevectors"]


def initial_codevectors(init, low, high, bins, n_codevectors, codevectors, rng) -> np.ndarray:
    """Initial codebook (K, d) for SVQ / SOM.

    ``init="grid"``: cell centres of a uniform grid (needs low, high, bins);
    ``init="uniform"``: ``n_codevectors`` points drawn uniformly in [low, high] from ``rng``;
    ``init="array"``: the given ``codevectors`` (K, d).
    """
    if init == "grid":
        if low is None or high is None or bins is None:
            raise AgentConfigError("init='grid' needs low, high and bins")
        return grid_points(low, high, bins)
    if init == "uniform":
        if low is None or high is None or n_codevectors is None:
            raise AgentConfigError("init='uniform' needs low, high and n_codevectors")
        k = check_int("n_codevectors", n_codevectors, minimum=1)
        lo, hi, _ = _validate_box(low, high, 1)
        return lo + (hi - lo) * rng.random((k, lo.size))
    if init == "array":
        if codevectors is None:
            raise AgentConfigError("init='array' needs codevectors")
        cv = np.asarray(codevectors, dtype=float)
        if cv.ndim != 2 or cv.shape[0] < 1 or not np.all(np.isfinite(cv)):
            raise AgentConfigError(f"codevectors must be a finite (K, d) array with K >= 1, got shape {cv.shape}")
        return cv.copy()
    raise AgentConfigError(f"init must be 'grid', 'uniform' or 'array', got {init!r}")


class SVQQuantizer(Quantizer):
    """Winner-take-all online VQ: ``mu_k <- mu_k + beta (x - mu_k)`` for the nearest k (Alg. 2).

    Parameters
    ----------
    init, low, high, bins, n_codevectors, codevectors
        Initial codebook, see ``initial_codevectors``. ``low``/``high`` in state units.
    step_size : float in (0, 1]
        beta_0, used when ``update`` is called without ``step_size`` (the agent normally
        passes its own decaying beta).
    step_decay : float in (0, 1]
        Own schedule ``beta_t = step_size * step_decay ** t``, t = number of samples used.
    """

    name = "svq"

    def __init__(self, dim, init="grid", low=None, high=None, bins=None, n_codevectors=None,
                 codevectors=None, step_size=0.05, step_decay=1.0, seed=0):
        super().__init__(dim, seed)
        self.init = init
        self.low = None if low is None else np.broadcast_to(np.asarray(low, float), (self.dim,)).copy()
        self.high = None if high is None else np.broadcast_to(np.asarray(high, float), (self.dim,)).copy()
        self.bins = bins
        self.n_codevectors = n_codevectors
        self.step_size = check_in_unit_interval("step_size", step_size)
        self.step_decay = check_in_unit_interval("step_decay", step_decay)
        self.mu = initial_codevectors(init, self.low, self.high, bins, n_codevectors, codevectors, self.rng)
        if self.mu.shape[1] != self.dim:
            raise AgentConfigError(f"initial codevectors have dimension {self.mu.shape[1]}, expected dim={self.dim}")
        self._init_mu = self.mu.copy()
        self.n_updates = 0

    def _beta(self, step_size):
        if step_size is None:
            return self.step_size * self.step_decay ** self.n_updates
        return check_in_unit_interval("step_size", step_size, allow_zero=True)

    def _move(self, x: np.ndarray, k: int, beta: float) -> None:
        self.mu[k] += beta * (x - self.mu[k])

    def update(self, x, step_size=None) -> list[Event]:
        x = np.atleast_2d(self._check_x(x))
        for row in x:
            beta = self._beta(step_size)
            k = int(np.argmin(self.divergence(row[None, :], self.mu)))
            self._move(row, k, beta)
            self.n_updates += 1
        return []

    def update_batch(self, X, step_size=None) -> list[Event]:
        """One mini-batch SA step with the states X (B, d): every codevector moves by the
        batch mean of the per-sample increments, winners taken at the codevectors before
        the batch (one (B, K) numpy operation)::

            mu_i <- mu_i + beta_B * (1/B) sum_b w_i(k_b) (x_b - mu_i)

        with k_b the nearest codevector of x_b, w the neighbourhood weights (SVQ: w_i(k) =
        [i == k]; SOM: see `SOMQuantizer`) and ``beta_B = 1 - prod_{i<B} (1 - beta_i)``,
        the total weight the per-sample recursion gives B samples (beta_i the per-sample
        step: ``step_size`` for all of them when given, else the own schedule, which
        advances by B). beta_B <= 1 and sum_b w / B <= 1, so each step is a convex
        combination; the fixed points are those of ``update`` (a codevector at the mean of
        its Voronoi cell, for SVQ); for B = 1 it is ``update`` (to rounding).
        """
        X = np.atleast_2d(self._check_x(X))
        B = X.shape[0]
        if B == 0:
            return []
        if step_size is None:
            betas = self.step_size * self.step_decay ** (self.n_updates + np.arange(B))
        else:
            betas = np.full(B, self._beta(step_size))
        beta_b = float(-np.expm1(np.log1p(-np.minimum(betas, 1.0)).sum())) if np.all(betas < 1.0) else 1.0
        winners = np.argmin(self.divergence.pairwise(X, self.mu), axis=1)     # (B,)
        w = self._batch_weights(winners)                                     # (B, K)
        total = w.sum(axis=0)                                                # (K,)
        self.mu += (beta_b / B) * (w.T @ X - total[:, None] * self.mu)
        self.n_updates += B
        return []

    def _batch_weights(self, winners: np.ndarray) -> np.ndarray:
        """Weights w (B, K) of codevector i for a sample won by ``winners[b]`` (SVQ: one-hot)."""
        w = np.zeros((winners.size, self.K))
        w[np.arange(winners.size), winners] = 1.0
        return w

    def get_params(self) -> dict:
        return {
            "dim": self.dim, "init": "array", "codevectors": self._init_mu.tolist(),
            "step_size": self.step_size, "step_decay": self.step_decay,
        }

    def get_state(self):
        return {"mu": self.mu.copy(), "n_updates": np.array(self.n_updates)}

    def set_state(self, state):
        super().set_state(state)
        self.n_updates = int(state["n_updates"])


class SOMQuantizer(SVQQuantizer):
    """Self-organising map on a lattice with a shrinking Gaussian neighbourhood (Alg. 3).

    The K = prod(lattice) codevectors sit on an integer lattice (any number of lattice
    dimensions, independent of d). For the winner k with lattice coordinate c_k every
    codevector moves ``mu_i += beta * w_i * (x - mu_i)`` with ``w_i = exp(-|g_i - c_k|^2 /
    (2 sigma^2))`` (lattice units). ``sigma_t = max(sigma_min, sigma0 * sigma_decay ** t)``
    per sample; once ``sigma <= sigma_min`` and ``sigma_min == 0`` it is the SVQ update.
    ``init="grid"`` with ``len(lattice) == d`` places the lattice on a grid over [low, high];
    otherwise use ``init="uniform"`` or ``"array"``. Replay and Welford normalisation (Alg.
    4-5) are options of the agent (``vq_replay_batch``, ``normalize``) so any quantizer can use
    them; the thesis used them with the SOM.
    """

    name = "som"

    def __init__(self, dim, lattice, init="grid", low=None, high=None, codevectors=None,
                 sigma0=1.0, sigma_decay=0.999, sigma_min=0.0, step_size=0.05, step_decay=1.0, seed=0):
        lat = np.asarray(lattice)
        if lat.ndim != 1 or lat.size < 1 or not np.issubdtype(lat.dtype, np.integer) or np.any(lat < 1):
            raise AgentConfigError(f"lattice must be a sequence of integers >= 1, got {lattice!r}")
        self.lattice = lat.astype(int)
        k = int(np.prod(self.lattice))
        if init == "grid" and self.lattice.size != dim:
            raise AgentConfigError(
                f"init='grid' needs len(lattice) == dim ({dim}), got lattice={lattice!r}; use init='uniform'"
            )
        super().__init__(dim, init=init, low=low, high=high, bins=self.lattice if init == "grid" else None,
                         n_codevectors=k, codevectors=codevectors, step_size=step_size,
                         step_decay=step_decay, seed=seed)
        if self.K != k:
            raise AgentConfigError(f"codevectors has {self.K} rows, lattice {lattice!r} needs {k}")
        self.sigma0 = check_nonnegative("sigma0", sigma0)
        self.sigma_decay = check_in_unit_interval("sigma_decay", sigma_decay)
        self.sigma_min = check_nonnegative("sigma_min", sigma_min)
        grids = np.meshgrid(*[np.arange(n) for n in self.lattice], indexing="ij")
        self.lattice_coords = np.stack([g.ravel() for g in grids], axis=1).astype(float)

    @property
    def sigma(self) -> float:
        return max(self.sigma_min, self.sigma0 * self.sigma_decay ** self.n_updates)

    def _move(self, x, k, beta):
        sigma = self.sigma
        if sigma < 1e-3:  # neighbours' weights < exp(-5e5): the winner-only (SVQ) update
            self.mu[k] += beta * (x - self.mu[k])
            return
        d2 = np.sum((self.lattice_coords - self.lattice_coords[k]) ** 2, axis=1)
        w = np.exp(-d2 / (2.0 * sigma * sigma))
        self.mu += beta * w[:, None] * (x - self.mu)

    def _batch_weights(self, winners):
        """Gaussian lattice neighbourhood (B, K) at the sigma of the batch's first sample
        (`update_batch`; the winner-only weights once sigma < 1e-3, as in ``_move``)."""
        sigma = self.sigma
        if sigma < 1e-3:
            return super()._batch_weights(winners)
        c = self.lattice_coords
        d2 = ((c[winners][:, None, :] - c[None, :, :]) ** 2).sum(axis=-1)
        return np.exp(-d2 / (2.0 * sigma * sigma))

    def get_params(self) -> dict:
        return {
            "dim": self.dim, "lattice": self.lattice.tolist(), "init": "array",
            "codevectors": self._init_mu.tolist(), "sigma0": self.sigma0,
            "sigma_decay": self.sigma_decay, "sigma_min": self.sigma_min,
            "step_size": self.step_size, "step_decay": self.step_decay,
        }
