"""Bregman divergences d_phi(x, mu) used by the quantizers (thesis §2.3.2).

Every divergence maps states ``x`` (..., d) and codevectors ``mu`` (..., d), broadcast
against each other, to non-negative values (...,): ``d(x[None, :], mu)`` gives the K
divergences of one state to K codevectors, ``d.pairwise(X, M)`` gives an (n, K) matrix.
For every Bregman divergence the minimiser of ``E[d(X, mu)]`` over mu is ``E[X]``, which is
what makes the ODA centroid update ``mu = sigma / rho`` valid for all three.

* ``SquaredEuclidean``: ``||x - mu||^2`` (phi = ||x||^2). Units: state units squared.
* ``GeneralizedI``: ``sum_i x_i log(x_i / mu_i) - x_i + mu_i`` (phi = sum x log x), for
  positive data only (values below ``floor`` are clipped to ``floor``).
* ``Mahalanobis``: ``(x - mu)^T S^-1 (x - mu)`` (phi = x^T S^-1 x), with S the online sample
  covariance of the states seen (Welford). This is the *squared* Mahalanobis distance: the
  thesis writes the square root, but only the square is a Bregman divergence. Before
  ``dim + 1`` samples S^-1 is the identity, so it starts as the squared Euclidean distance.
  The precision matrix is refreshed every ``refresh_every`` observed samples (inverting a
  d x d matrix per sample would dominate the ODA update at small K).
"""

from __future__ import annotations

import numpy as np

from .errors import AgentConfigError, check_int, check_positive
from .normalization import OnlineCovariance

__all__ = ["Divergence", "SquaredEuclidean", "GeneralizedI", "Mahalanobis", "make_divergence"]


class Divergence:
    """Base class. Subclasses implement ``__call__``; stateful ones override ``observe``."""

    name = "base"

    def scale(self, dim: int) -> np.ndarray:
        """Per-dimension length (d,) of one divergence unit; ODA scales its perturbations by it."""
        return np.ones(dim)

    def __call__(self, x: np.ndarray, mu: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def pairwise(self, x: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """(n, d) states and (K, d) codevectors -> (n, K) divergences."""
        return self(np.asarray(x)[:, None, :], np.asarray(mu)[None, :, :])

    def one_to_many(self, x: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """One state (d,) and codevectors (K, d) -> (K,) divergences."""
        return self(x[None, :], mu)

    def observe(self, x: np.ndarray) -> None:
        """Update internal statistics with states (d,) or (n, d); no-op by default."""

    def get_params(self) -> dict:
        return {"name": self.name}

    def get_state(self) -> dict[str, np.ndarray]:
        return {}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what ``get_state`` returned; no-op for stateless divergences."""


class SquaredEuclidean(Divergence):
    name = "euclidean"

    def __call__(self, x, mu):
        diff = np.asarray(x) - np.asarray(mu)
        return (diff * diff).sum(axis=-1)

    def one_to_many(self, x, mu):
        diff = mu - x
        return np.einsum("ij,ij->i", diff, diff)


class GeneralizedI(Divergence):
    """Generalised I-divergence (unnormalised KL) for positive data."""

    name = "i_divergence"

    def __init__(self, floor: float = 1e-9):
        self.floor = check_positive("floor", floor)

    def __call__(self, x, mu):
        x = np.maximum(np.asarray(x, dtype=float), self.floor)
        mu = np.maximum(np.asarray(mu, dtype=float), self.floor)
        return np.sum(x * (np.log(x) - np.log(mu)) - x + mu, axis=-1)

    def get_params(self) -> dict:
        return {"name": self.name, "floor": self.floor}


class Mahalanobis(Divergence):
    """Squared Mahalanobis distance with an online covariance (the thesis's normalisation)."""

    name = "mahalanobis"

    def __init__(self, dim: int, reg: float = 1e-6, refresh_every: int = 50):
        self.dim = check_int("dim", dim, minimum=1)
        self.reg = check_positive("reg", reg)
        self.refresh_every = check_int("refresh_every", refresh_every, minimum=1)
        self.cov = OnlineCovariance(self.dim, reg=self.reg)
        self.precision = np.eye(self.dim)
        self._since_refresh = 0

    def set_precision(self, precision: np.ndarray) -> None:
        """Fix S^-1 by hand (d, d), e.g. in tests; later ``observe`` calls still refresh it."""
        p = np.asarray(precision, dtype=float)
        if p.shape != (self.dim, self.dim):
            raise AgentConfigError(f"precision must have shape ({self.dim}, {self.dim}), got {p.shape}")
        self.precision = p.copy()

    def observe(self, x: np.ndarray) -> None:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        self.cov.update(x)
        self._since_refresh += x.shape[0]
        if self._since_refresh >= self.refresh_every or self.cov.count == self.cov.min_count:
            self.precision = self.cov.precision()
            self._since_refresh = 0

    def scale(self, dim: int) -> np.ndarray:
        if self.cov.count < self.cov.min_count:
            return np.ones(dim)
        return np.sqrt(np.maximum(np.diag(self.cov.cov), self.reg))

    def __call__(self, x, mu):
        diff = np.asarray(x) - np.asarray(mu)
        return np.einsum("...i,ij,...j->...", diff, self.precision, diff)

    def get_params(self) -> dict:
        return {"name": self.name, "dim": self.dim, "reg": self.reg, "refresh_every": self.refresh_every}

    def get_state(self) -> dict[str, np.ndarray]:
        state = {f"cov_{k}": v for k, v in self.cov.get_state().items()}
        state["precision"] = self.precision.copy()
        state["since_refresh"] = np.array(self._since_refresh)
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.cov.set_state({k[4:]: v for k, v in state.items() if k.startswith("cov_")})
        self.precision = np.asarray(state["precision"], dtype=float).copy()
        self._since_refresh = int(state["since_refresh"])


def make_divergence(name: str, dim: int, **params) -> Divergence:
    """Build a divergence by name: "euclidean", "i_divergence" or "mahalanobis"."""
    try:
        if name == "euclidean":
            return SquaredEuclidean(**params)
        if name == "i_divergence":
            return GeneralizedI(**params)
        if name == "mahalanobis":
            return Mahalanobis(dim, **params)
    except TypeError as exc:
        raise AgentConfigError(f"bad parameters for divergence {name!r}: {exc}") from None
    raise AgentConfigError(
        f"divergence must be one of 'euclidean', 'i_divergence', 'mahalanobis', got {name!r}"
    )
