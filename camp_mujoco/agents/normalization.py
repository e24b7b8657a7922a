"""Online estimates of mean and (co)variance: Welford's algorithm (thesis Alg. 4-5).

``WelfordNormalizer`` keeps a per-feature running mean and variance and standardises states
(Alg. 5: ``x_hat = (x - mean) / sqrt(var + eps)``). ``OnlineCovariance`` keeps the full
covariance matrix with the same recursion (used by the Mahalanobis divergence). Both are
exact: after n samples they equal ``np.mean`` and ``np.var(ddof=1)`` / ``np.cov`` of those
samples, up to rounding. Shapes: a state is ``(d,)``; batches are ``(n, d)``.
"""

from __future__ import annotations

import numpy as np

from .errors import AgentConfigError, check_int, check_positive

__all__ = ["WelfordNormalizer", "OnlineCovariance"]


class WelfordNormalizer:
    """Running per-feature mean and sample variance (Alg. 4) and standardisation (Alg. 5).

    Parameters
    ----------
    dim : int
        State dimension d.
    eps : float
        Added to the variance before the square root in ``transform`` (same units as the
        variance, i.e. state units squared). Default 1e-8.

    While fewer than two samples are seen the variance is unknown, so ``transform`` only
    centres (returns ``x - mean``).
    """

    def __init__(self, dim: int, eps: float = 1e-8):
        self.dim = check_int("dim", dim, minimum=1)
        self.eps = check_positive("eps", eps)
        self.count = 0
        self.mean = np.zeros(self.dim)
        self.m2 = np.zeros(self.dim)
        self._inv_std = np.ones(self.dim)

    @property
    def var(self) -> np.ndarray:
        """Sample variance ``M2 / (n - 1)``, shape (d,); zeros while n < 2."""
        if self.count < 2:
            return np.zeros(self.dim)
        return self.m2 / (self.count - 1)

    def update(self, x: np.ndarray) -> None:
        """Fold one state (d,) or a batch (n, d) into the running estimates, in order."""
        x = np.asarray(x, dtype=float)
        for row in np.atleast_2d(x):
            self.count += 1
            delta = row - self.mean
            self.mean = self.mean + delta / self.count
            self.m2 = self.m2 + delta * (row - self.mean)
        self._refresh()

    def _refresh(self) -> None:
        self._inv_std = 1.0 / np.sqrt(self.var + self.eps) if self.count >= 2 else np.ones(self.dim)

    def transform(self, x: np.ndarray) -> np.ndarray:
        """Standardise a state (d,) or batch (n, d) with the current estimates."""
        return (np.asarray(x, dtype=float) - self.mean) * self._inv_std

    def inverse_transform(self, z: np.ndarray) -> np.ndarray:
        """The state (d,) or batch (n, d) that ``transform`` maps to ``z``."""
        return np.asarray(z, dtype=float) / self._inv_std + self.mean

    def get_state(self) -> dict[str, np.ndarray]:
        return {"count": np.array(self.count), "mean": self.mean.copy(), "m2": self.m2.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        mean = np.asarray(state["mean"], dtype=float)
        if mean.shape != (self.dim,):
            raise AgentConfigError(f"normalizer mean must have shape ({self.dim},), got {mean.shape}")
        self.count = int(state["count"])
        self.mean = mean.copy()
        self.m2 = np.asarray(state["m2"], dtype=float).copy()
        self._refresh()


class OnlineCovariance:
    """Running mean and full sample covariance by Welford's recursion.

    ``C_n = C2_n / (n - 1)`` with ``C2 += outer(x - mean_old, x - mean_new)``. ``precision``
    returns ``inv(C + reg * I)``; until ``min_count`` samples are seen it returns the
    identity, so a Mahalanobis divergence starts as the squared Euclidean one.
    """

    def __init__(self, dim: int, reg: float = 1e-6, min_count: int | None = None):
        self.dim = check_int("dim", dim, minimum=1)
        self.reg = check_positive("reg", reg)
        self.min_count = check_int("min_count", dim + 1 if min_count is None else min_count, minimum=2)
        self.count = 0
        self.mean = np.zeros(self.dim)
        self.c2 = np.zeros((self.dim, self.dim))

    @property
    def cov(self) -> np.ndarray:
        """Sample covariance (d, d); zeros while n < 2."""
        if self.count < 2:
            return np.zeros((self.dim, self.dim))
        return self.c2 / (self.count - 1)

    def update(self, x: np.ndarray) -> None:
        """Fold one state (d,) or a batch (n, d) in, in order."""
        for row in np.atleast_2d(np.asarray(x, dtype=float)):
            self.count += 1
            delta = row - self.mean
            self.mean = self.mean + delta / self.count
            self.c2 = self.c2 + np.outer(delta, row - self.mean)

    def precision(self) -> np.ndarray:
        """Inverse of the regularised covariance (d, d); identity before ``min_count`` samples."""
        if self.count < self.min_count:
            return np.eye(self.dim)
        cov = self.cov
        cov = 0.5 * (cov + cov.T) + self.reg * np.eye(self.dim)
        return np.linalg.inv(cov)

    def get_state(self) -> dict[str, np.ndarray]:
        return {"count": np.array(self.count), "mean": self.mean.copy(), "c2": self.c2.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.count = int(state["count"])
        self.mean = np.asarray(state["mean"], dtype=float).copy()
        self.c2 = np.asarray(state["c2"], dtype=float).copy()
