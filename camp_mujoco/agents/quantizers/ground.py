"""The explored ground: which parts of a state box the agent has visited, each part once.

States are binned on a regular grid of ``bin_width`` (state units) over the box [low, high];
a bin counts as explored once any state fell into it, and stands for the mean of the states
seen in it (a point on the ground the robot reached, never inside a shelf it could not
enter), however often it was visited. Quantizers that spread their cells over the space the
agent has reached, rather than over its visits, read it (``voda``'s relaxation, the k-d
tree's splits). States outside the box count in the nearest edge bin.
"""

from __future__ import annotations

import numpy as np

from ..errors import AgentConfigError

__all__ = ["ExploredGround", "state_box"]

#: most bins the grid may have (8 MB of float64 sums at d = 2)
MAX_BINS = 1 << 19


def state_box(what: str, dim: int, low, high) -> tuple[np.ndarray, np.ndarray]:
    """``low``, ``high`` as float arrays (d,), or AgentConfigError naming ``what`` when the
    box is missing, of the wrong shape, not finite or empty."""
    lo = None if low is None else np.asarray(low, dtype=float)
    hi = None if high is None else np.asarray(high, dtype=float)
    if lo is None or hi is None or lo.shape != (dim,) or hi.shape != (dim,) \
            or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise AgentConfigError(f"{what} needs a finite state box with high > low "
                               f"(a bounded observation space, not normalised); got low={low!r}, high={high!r}")
    return lo, hi


class ExploredGround:
    """Visited bins of width ``bin_width`` over the box [low, high] (d,) (module docstring).

    ``what`` names the setting in errors (e.g. ``"relax_bin"``)."""

    def __init__(self, low: np.ndarray, high: np.ndarray, bin_width: float, what: str = "bin width",
                 key: str = "ground"):
        self.low = np.asarray(low, dtype=float)
        self.high = np.asarray(high, dtype=float)
        self.bin_width = float(bin_width)
        self.shape = tuple(int(n) for n in np.maximum(np.ceil((self.high - self.low) / bin_width), 1))
        n_bins = int(np.prod(self.shape, dtype=float))
        if n_bins > MAX_BINS:
            raise AgentConfigError(f"{what}={bin_width!r} makes {n_bins} bins over the state box "
                                   f"(at most {MAX_BINS}); use a wider {what}")
        self.count = np.zeros(n_bins)                 # states seen per bin (n_bins,)
        self.total = np.zeros((n_bins, self.low.size))  # their sum per bin (n_bins, d)
        self.key = key  # prefix of the state arrays (``get_state``)

    def covers(self, low, high) -> bool:
        """Whether this grid was built over the box [low, high] (a re-bind keeps it then)."""
        return np.array_equal(self.low, low) and np.array_equal(self.high, high)

    def bins(self, X: np.ndarray) -> np.ndarray:
        """Flat bin index (m,) of each state of X (m, d)."""
        cell = np.floor((X - self.low) / self.bin_width).astype(np.intp)
        cell = np.clip(cell, 0, np.array(self.shape) - 1)
        return np.ravel_multi_index(tuple(cell.T), self.shape)

    def add(self, X: np.ndarray) -> None:
        """Record states X (m, d)."""
        flat = self.bins(X)
        np.add.at(self.count, flat, 1.0)
        np.add.at(self.total, flat, X)

    def points(self) -> np.ndarray:
        """One point per explored bin, the mean of its states (M, d)."""
        seen = self.count > 0
        return self.total[seen] / self.count[seen][:, None]

    @property
    def bin_volume(self) -> float:
        """Volume of one bin [state units^d]."""
        return self.bin_width ** self.low.size

    def get_state(self) -> dict[str, np.ndarray]:
        return {f"{self.key}_n": self.count.copy(), f"{self.key}_s": self.total.copy()}

    def set_state(self, state: dict, who: str) -> None:
        """Restore ``get_state``'s arrays (absent: nothing explored); AgentConfigError naming
        ``who`` when they do not match this grid."""
        n_key, s_key = f"{self.key}_n", f"{self.key}_s"
        count = np.asarray(state.get(n_key, np.zeros(self.count.shape)), dtype=float)
        total = np.asarray(state.get(s_key, np.zeros(self.total.shape)), dtype=float)
        if count.shape != self.count.shape or total.shape != self.total.shape \
                or not (np.isfinite(count).all() and np.isfinite(total).all()) or (count < 0).any():
            raise AgentConfigError(f"{who} state: {n_key} / {s_key} have shapes {count.shape} / "
                                   f"{total.shape}, expected {self.count.shape} / {self.total.shape} "
                                   "with finite values and counts >= 0")
        self.count, self.total = count.copy(), total.copy()
