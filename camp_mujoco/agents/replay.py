"""A fixed-capacity ring buffer of transitions with seeded uniform sampling."""

from __future__ import annotations

import numpy as np

from .errors import check_int

__all__ = ["ReplayBuffer"]


class ReplayBuffer:
    """Stores (obs (d,), action, reward, next_obs (d,), terminated); oldest overwritten first.

    Observations are stored raw (un-normalised): indices are recomputed with the current
    quantizer whenever a transition is replayed, because the state aggregation moves.
    """

    def __init__(self, capacity: int, dim: int):
        self.capacity = check_int("replay_capacity", capacity, minimum=1)
        self.dim = check_int("dim", dim, minimum=1)
        self.obs = np.zeros((self.capacity, self.dim))
        self.next_obs = np.zeros((self.capacity, self.dim))
        self.action = np.zeros(self.capacity, dtype=np.int64)
        self.reward = np.zeros(self.capacity)
        self.terminated = np.zeros(self.capacity, dtype=bool)
        self.priority = np.zeros(self.capacity)  # |TD error| at storage (prioritised sampling)
        self.size = 0
        self.pos = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action, reward, next_obs, terminated, priority: float = 0.0) -> None:
        i = self.pos
        self.priority[i] = priority
        self.obs[i] = obs
        self.next_obs[i] = next_obs
        self.action[i] = action
        self.reward[i] = reward
        self.terminated[i] = terminated
        self.pos = (self.pos + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def add_batch(self, obs, action, reward, next_obs, terminated, priority) -> None:
        """``add`` for n transitions at once, in order: obs, next_obs (n, d); action,
        reward, terminated, priority (n,). The same buffer contents as n ``add`` calls."""
        n = len(action)
        if n == 0:
            return
        if n > self.capacity:  # only the last ``capacity`` would survive n adds
            cut = n - self.capacity
            self.pos = (self.pos + cut) % self.capacity
            self.size = min(self.size + cut, self.capacity)
            obs, action, reward, next_obs, terminated, priority = (
                np.asarray(v)[cut:] for v in (obs, action, reward, next_obs, terminated, priority))
            n = self.capacity
        idx = (self.pos + np.arange(n)) % self.capacity
        self.obs[idx] = obs
        self.next_obs[idx] = next_obs
        self.action[idx] = action
        self.reward[idx] = reward
        self.terminated[idx] = terminated
        self.priority[idx] = priority
        self.pos = (self.pos + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample_indices(self, batch: int, rng: np.random.Generator) -> np.ndarray:
        """``batch`` indices drawn uniformly with replacement from the stored transitions."""
        return rng.integers(0, self.size, size=batch)

    def sample_prioritized(self, batch: int, rng: np.random.Generator, exponent: float) -> np.ndarray:
        """``batch`` indices drawn with replacement, P(i) proportional to
        (priority_i + 1e-3) ** exponent (one uniform draw per index, inverse CDF)."""
        weights = (self.priority[: self.size] + 1e-3) ** exponent
        cdf = np.cumsum(weights)
        idx = np.searchsorted(cdf, rng.random(batch) * cdf[-1], side="right")
        return np.minimum(idx, self.size - 1)

    def get_state(self) -> dict[str, np.ndarray]:
        return {"obs": self.obs.copy(), "next_obs": self.next_obs.copy(), "action": self.action.copy(),
                "reward": self.reward.copy(), "terminated": self.terminated.copy(),
                "priority": self.priority.copy(),
                "size": np.array(self.size), "pos": np.array(self.pos)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for name in ("obs", "next_obs", "action", "reward", "terminated"):
            arr = np.asarray(state[name])
            if arr.shape != getattr(self, name).shape:
                raise ValueError(f"replay {name} has shape {arr.shape}, expected {getattr(self, name).shape}")
            setattr(self, name, arr.astype(getattr(self, name).dtype).copy())
        # checkpoints written before prioritised sampling existed have no priorities
        priority = np.asarray(state.get("priority", np.zeros(self.capacity)), dtype=float)
        if priority.shape != (self.capacity,):
            raise ValueError(f"replay priority has shape {priority.shape}, expected ({self.capacity},)")
        self.priority = priority.copy()
        self.size = int(state["size"])
        self.pos = int(state["pos"])
