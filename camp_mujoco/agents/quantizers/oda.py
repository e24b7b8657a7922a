"""Online deterministic annealing (ODA; Mavridis & Baras; thesis §2.3.2 and Alg. 6).

State per codevector k: ``rho_k`` (estimate of p(mu_k)), ``sigma_k`` (estimate of
E[X p(mu_k|X)], shape (d,)) and ``mu_k = sigma_k / rho_k``. For each sample x at temperature T:

    p(mu_k | x) = rho_k exp(-d(x, mu_k) / T) / sum_j rho_j exp(-d(x, mu_j) / T)   (Gibbs, eq. 2.17)
    rho_k   <- rho_k   + beta_n (p(mu_k|x)     - rho_k)                          (eq. 2.20)
    sigma_k <- sigma_k + beta_n (x p(mu_k|x)   - sigma_k)                        (eq. 2.19)
    mu_k    <- sigma_k / rho_k

with ``beta_n = 1 / (1 + bb_init + n * bb_step)``, n = samples since the level started
(thesis defaults bb_init = bb_step = 0.9: ``beta`` and ``beta_step``).

Annealing: at the start of each temperature level every codevector is duplicated and the
copy perturbed by ``perturb * sqrt(T) * scale * u``, u ~ U[-1, 1]^d (``scale`` is the
per-dimension standard deviation for Mahalanobis, 1 otherwise; rho is halved between the two).
The level converges when ``max_k d(mu_k_before, mu_k_after) < conv_tol * T * (1 + bb_init) /
(1 + bb)`` has held ``conv_count`` times (not necessarily in a row, as in the reference), or
after ``max_level_steps`` samples if that is set. Then codevectors closer than
``merge_threshold * T`` are merged (the pair that did not bifurcate), codevectors with
``rho < prune_threshold`` are pruned, and T <- gamma T (the first levels use
``gamma_schedule``, then ``gamma``). Annealing ends (``done`` True; codevectors frozen unless ``track_step`` > 0) after
the level at T <= T_min, or once K == K_max at the end of a level.

Temperatures are real temperatures in divergence units. The reference package and the
thesis use lambda in (0, 1) with T = lambda / (1 - lambda): thesis T_max = 0.9 is T = 9 here.

K_max: to keep K <= K_max at all times only the ``K_max - K`` codevectors with the largest
rho are split when 2K would exceed K_max (the reference lets K overshoot and then reverts to
the previous level).

Update forms (``update_mode``):

* ``"sequential"``: Alg. 6 literally; codevector k's Gibbs probability uses the rho and mu
  of codevectors 0..k-1 already updated with this sample. The reference recomputes all K
  divergences for every k (O(K^2 d) per sample); we keep the K unnormalised Gibbs weights and
  their sum and change only entry k after k moves, which gives the same numbers in O(K d),
  but in a Python loop over k.
* ``"batch"`` (thesis extension (3)): all K probabilities are computed from the codevectors
  before the sample and all codevectors move at once; O(K d) numpy vector operations with no
  Python loop over k. It is not the same iteration: in the sequential form a codevector that
  moved towards x raises its own weight and lowers the others' within the same sample. The
  thesis (Fig. 5.8) saw the batch form merge codevectors back together late in training.
"""

from __future__ import annotations

import numpy as np

from ..divergences import make_divergence
from ..errors import AgentConfigError, ObservationError, check_in_unit_interval, check_int, check_nonnegative, check_positive
from .base import Event, Merge, Prune, Quantizer, Split

__all__ = ["ODAQuantizer"]


class ODAQuantizer(Quantizer):
    """Online deterministic annealing quantizer; see the module docstring for the algorithm.

    Parameters (units: T and thresholds are in divergence units, i.e. state units squared)
    ----------
    dim : int               state dimension d
    K_max : int >= 1        maximum number of codevectors
    T_max, T_min : float    start and final temperature, T_max > T_min > 0 (default 9.0, 1e-3)
    gamma : float in (0,1)  cooling factor T <- gamma T (default 0.8)
    gamma_schedule : list   cooling factors of the first levels (default [])
    divergence : str        "euclidean" | "i_divergence" | "mahalanobis"
    divergence_params : dict  keyword arguments of the divergence
    perturb : float >= 0    perturbation size relative to sqrt(T) (default 0.1)
    merge_threshold : float  merge when d(mu_i, mu_j) < merge_threshold * T (default 0.5)
    prune_threshold : float  prune when rho_k < prune_threshold (default 1e-4)
    conv_tol, conv_count    convergence test, see module docstring (default 0.01, 5)
    bb_init, bb_step        SA step size beta_n = 1/(1 + bb_init + n bb_step) (0.9, 0.9)
    max_level_steps : int or None  force the end of a level after this many samples
    update_mode : "batch" | "sequential"
    init_codevector : (d,) or None  the single codevector before any data; default: the
        first sample seen
    track_step : float in [0, 1)  0 (default, the algorithm as published): the codebook
        freezes when annealing ends. > 0: it keeps following the data with this constant
        SA step at the final temperature, K fixed (see ``_track``). The final temperature
        is the one annealing ended at: T_min, or a higher T when K reached the budget
        first, where the Gibbs weights can span the whole state space and tracking pulls
        every codevector towards the data's mean (voda with ``anneal_K_max``: all of them
        to one point, ``benchmarks/results/grid_vs_oda_2000ep/tuning.md``, candidate 27)
    track_temperature : float > 0 or None  None (default): tracking runs at the temperature
        annealing ended at. A number [divergence units]: T is set to it when annealing
        ends (with ``track_step`` > 0 only), e.g. T_min for a Lloyd-like relaxation in
        which each codevector follows the states of its own cell. That follows the visit
        density: voda's grown codebook bunches where the robot spends its time (candidate
        28 of the same tuning.md)
    """

    name = "oda"

    def __init__(self, dim, K_max=64, T_max=9.0, T_min=1e-3, gamma=0.8, gamma_schedule=(),
                 divergence="euclidean", divergence_params=None, perturb=0.1, merge_threshold=0.5,
                 prune_threshold=1e-4, conv_tol=0.01, conv_count=5, bb_init=0.9, bb_step=0.9,
                 max_level_steps=None, update_mode="batch", init_codevector=None,
                 track_step=0.0, track_temperature=None, seed=0):
        super().__init__(dim, seed)
        self.K_max = check_int("K_max", K_max, minimum=1)
        self.T_max = check_positive("T_max", T_max)
        self.T_min = check_positive("T_min", T_min)
        if self.T_min >= self.T_max:
            raise AgentConfigError(f"T_min must be < T_max, got T_min={T_min!r}, T_max={T_max!r}")
        self.gamma = check_in_unit_interval("gamma", gamma)
        if self.gamma >= 1.0:
            raise AgentConfigError(f"gamma must lie in (0, 1), got {gamma!r}")
        self.gamma_schedule = [check_in_unit_interval(f"gamma_schedule[{i}]", g) for i, g in enumerate(gamma_schedule)]
        self.divergence_name = divergence
        self.divergence_params = dict(divergence_params or {})
        self.divergence = make_divergence(divergence, self.dim, **self.divergence_params)
        self.perturb = check_nonnegative("perturb", perturb)
        self.merge_threshold = check_nonnegative("merge_threshold", merge_threshold)
        self.prune_threshold = check_nonnegative("prune_threshold", prune_threshold)
        self.conv_tol = check_positive("conv_tol", conv_tol)
        self.conv_count = check_int("conv_count", conv_count, minimum=1)
        self.bb_init = check_nonnegative("bb_init", bb_init)
        self.bb_step = check_positive("bb_step", bb_step)
        self.max_level_steps = None if max_level_steps is None else check_int("max_level_steps", max_level_steps, minimum=1)
        if update_mode not in ("batch", "sequential"):
            raise AgentConfigError(f"update_mode must be 'batch' or 'sequential', got {update_mode!r}")
        self.update_mode = update_mode
        self.track_step = check_nonnegative("track_step", track_step)
        if self.track_step >= 1.0:
            raise AgentConfigError(f"track_step must lie in [0, 1), got {track_step!r}")
        self.track_temperature = (None if track_temperature is None
                                  else check_positive("track_temperature", track_temperature))
        if init_codevector is None:
            self.init_codevector = None
            mu0 = np.zeros((1, self.dim))
        else:
            mu0 = np.asarray(init_codevector, dtype=float).reshape(1, -1)
            if mu0.shape != (1, self.dim) or not np.all(np.isfinite(mu0)):
                raise AgentConfigError(f"init_codevector must be a finite length-{self.dim} vector, got {init_codevector!r}")
            self.init_codevector = mu0[0].tolist()
        self.mu = mu0
        self.rho = np.ones(1)
        self.sigma = mu0.copy()
        self.T = self.T_max
        self.level = 0            # converged temperature levels so far
        self.n_level = 0          # samples seen in the current level
        self.bb = self.bb_init
        self.conv_hits = 0
        self.perturbed = False
        self.done = False
        self.initialized = init_codevector is not None
        self.n_samples = 0
        self.history: list[tuple[int, float, int]] = []  # (samples, T, K) at each level end

    # ------------------------------------------------------------------ helpers
    def gibbs(self, x: np.ndarray) -> np.ndarray:
        """Association probabilities p(mu_k | x), shape (K,), at the current T (eq. 2.17)."""
        d = self.divergence(np.asarray(x, dtype=float)[None, :], self.mu)
        g = self.rho * np.exp((d.min() - d) / self.T)
        return g / g.sum()

    def _anneal_budget(self) -> int:
        """Codevectors annealing may create (K_max here; a subclass may keep some back)."""
        return self.K_max

    def _perturb(self) -> list[Event]:
        n_new = min(self.K, self._anneal_budget() - self.K)
        events: list[Event] = []
        if n_new > 0:
            order = np.argsort(-self.rho, kind="stable")[:n_new]
            parents = np.sort(order)
            scale = self.perturb * np.sqrt(self.T) * self.divergence.scale(self.dim)
            noise = self.rng.uniform(-1.0, 1.0, size=(n_new, self.dim)) * scale
            events = self._duplicate(parents, noise)
        self._start_level()
        return events

    def _duplicate(self, parents: np.ndarray, displacement: np.ndarray) -> list[Event]:
        """Append a copy of each codevector in ``parents`` (sorted), displaced by the rows of
        ``displacement``; rho is halved between parent and copy."""
        k0 = self.K
        self.rho[parents] *= 0.5
        child_mu = self.mu[parents] + displacement
        if self.divergence_name == "i_divergence":
            child_mu = np.maximum(child_mu, self.divergence.floor)
        self.mu = np.vstack([self.mu, child_mu])
        self.rho = np.concatenate([self.rho, self.rho[parents]])
        self.sigma = self.mu * self.rho[:, None]
        return [Split(int(p), k0 + i) for i, p in enumerate(parents)]

    def _start_level(self) -> None:
        self.perturbed = True
        self.n_level = 0
        self.bb = self.bb_init
        self.conv_hits = 0

    def _sa_batch(self, x: np.ndarray, beta: float) -> np.ndarray:
        mu_old = self.mu
        if self.divergence_name == "euclidean":
            diff = mu_old - x
            d = np.einsum("ij,ij->i", diff, diff)
        else:
            d = self.divergence(x[None, :], mu_old)
        g = np.exp((d.min() - d) * (1.0 / self.T))
        g *= self.rho
        bp = g * (beta / g.sum())            # beta * p(mu_k | x)
        self.rho *= 1.0 - beta
        self.rho += bp
        self.sigma *= 1.0 - beta
        self.sigma += bp[:, None] * x
        self.mu = self.sigma / self.rho[:, None]
        return self.mu

    def _sa_sequential(self, x: np.ndarray, beta: float) -> np.ndarray:
        div = self.divergence
        mu = self.mu.copy()
        d = div(x[None, :], mu)
        shift = d.min()
        inv_t = 1.0 / self.T
        g = self.rho * np.exp((shift - d) * inv_t)
        z = g.sum()
        for k in range(mu.shape[0]):
            p = g[k] / z
            self.rho[k] += beta * (p - self.rho[k])
            self.sigma[k] += beta * (p * x - self.sigma[k])
            mu[k] = self.sigma[k] / self.rho[k]
            gk = self.rho[k] * np.exp((shift - float(div(x, mu[k]))) * inv_t)
            z += gk - g[k]
            g[k] = gk
        self.mu = mu
        return mu

    def _end_level(self) -> list[Event]:
        events: list[Event] = []
        thr = self.merge_threshold * self.T
        i = 0
        while i < self.K:
            for j in range(self.K - 1, i, -1):
                if float(self.divergence(self.mu[i], self.mu[j])) < thr:
                    self.rho[i] += self.rho[j]
                    self._delete(j)
                    events.append(Merge(i, j))
            i += 1
        self.sigma = self.mu * self.rho[:, None]
        k = 0
        while k < self.K:
            if self.K > 1 and self.rho[k] < self.prune_threshold:
                self._delete(k)
                self.sigma = self.mu * self.rho[:, None]
                events.append(Prune(k))
            else:
                k += 1
        self.level += 1
        self.history.append((self.n_samples, self.T, self.K))
        if self.T <= self.T_min or self.K >= self._anneal_budget():
            self.done = True
            if self.track_step > 0.0 and self.track_temperature is not None:
                self.T = self.track_temperature
        else:
            idx = self.level - 1
            g = self.gamma_schedule[idx] if idx < len(self.gamma_schedule) else self.gamma
            self.T = max(g * self.T, self.T_min)
        self.perturbed = False
        return events

    def _delete(self, j: int) -> None:
        self.mu = np.delete(self.mu, j, axis=0)
        self.rho = np.delete(self.rho, j)
        self.sigma = np.delete(self.sigma, j, axis=0)

    # ------------------------------------------------------------------ API
    def update(self, x, step_size=None) -> list[Event]:
        """One ODA step per state in x (d,) or (n, d), in order. ``step_size`` is ignored
        (ODA has its own SA schedule beta_n); returns the split / merge / prune events."""
        x = np.atleast_2d(self._check_x(x))
        events: list[Event] = []
        for row in x:
            if self.done:
                if self.track_step > 0.0:
                    self._track(row)
                    continue
                break
            if self.divergence_name == "i_divergence" and np.any(row <= 0):
                raise ObservationError(f"the generalised I-divergence needs positive states, got {row.tolist()}")
            self.n_samples += 1
            self.divergence.observe(row)
            if not self.initialized:
                self.mu = row[None, :].copy()
                self.sigma = self.mu * self.rho[:, None]
                self.initialized = True
            if not self.perturbed:
                events.extend(self._perturb())
            mu_old = self.mu
            beta = 1.0 / (1.0 + self.bb)
            mu_new = self._sa_batch(row, beta) if self.update_mode == "batch" else self._sa_sequential(row, beta)
            self.bb += self.bb_step
            self.n_level += 1
            if self.divergence_name == "euclidean":
                dm = mu_new - mu_old
                move = float(np.einsum("ij,ij->i", dm, dm).max())
            else:
                move = float(self.divergence(mu_old, mu_new).max())
            if move < self.conv_tol * self.T * (1.0 + self.bb_init) / (1.0 + self.bb):
                self.conv_hits += 1
            if self._level_over():
                events.extend(self._end_level())
        return events

    def update_batch(self, X, step_size=None) -> list[Event]:
        """One mini-batch SA step of ODA with the states X (B, d); returns the events
        (``step_size`` is ignored, as in ``update``).

        The Gibbs association of all B states at the current T, rho and mu (one (B, K)
        numpy operation; the ``"batch"`` form, codevectors fixed during the batch), and the
        batch mean of the per-sample SA increments::

            rho_k   <- rho_k   + beta_B (mean_b p(mu_k|x_b)       - rho_k)
            sigma_k <- sigma_k + beta_B (mean_b x_b p(mu_k|x_b)   - sigma_k)

        with ``beta_B = 1 - prod_{i<B} (1 - beta_{n+i})``: the total weight the per-sample
        recursion gives the B new samples (beta_n = 1 / (1 + bb_init + n bb_step) as in
        ``update``), so the level's schedule still counts samples and ``n_level``,
        ``n_samples`` and ``bb`` advance by B. The fixed points are those of ``update``
        (rho_k = E[p(mu_k|X)], mu_k = E[X p(mu_k|X)] / rho_k at each T); with B = 1 it is
        ``update`` with ``update_mode="batch"`` number for number (tested).

        Once per batch: the start-of-level duplication (before the step), the convergence
        test ``max_k d(mu_k_before, mu_k_after) < conv_tol * T * (1 + bb_init) / (1 + bb) *
        beta_B / beta_first`` (beta_first: the per-sample step of the batch's first sample;
        for B = 1 it is ``update``'s test; the move of a batch step grows with beta_B while
        the batch mean's noise shrinks with B, so this keeps the test's meaning), and the end-of-level merge / prune / cooling when the level is
        over, so ``max_level_steps`` may be overshot by at most B - 1 samples. After
        annealing: nothing (``track_step`` 0) or one tracking step with ``1 - (1 -
        track_step)^B``. ``update_mode="sequential"`` has no mini-batch form: an
        ``AgentConfigError`` names ``update`` as the alternative.
        """
        if self.update_mode != "batch":
            raise AgentConfigError(
                "ODA update_batch implements the 'batch' association only; with "
                "update_mode='sequential' use the per-sample update(x)")
        X = np.atleast_2d(self._check_x(X))
        if X.shape[0] == 0 or (self.done and self.track_step <= 0.0):
            return []
        if self.divergence_name == "i_divergence" and np.any(X <= 0):
            bad = X[np.any(X <= 0, axis=1)][0]
            raise ObservationError(f"the generalised I-divergence needs positive states, got {bad.tolist()}")
        B = X.shape[0]
        self.n_samples += B
        self.divergence.observe(X)
        if self.done:  # tracking after annealing, K fixed
            self._sa_minibatch(X, 1.0 - (1.0 - self.track_step) ** B)
            return []
        events: list[Event] = []
        if not self.initialized:
            self.mu = X[:1].copy()
            self.sigma = self.mu * self.rho[:, None]
            self.initialized = True
        if not self.perturbed:
            events.extend(self._perturb())
        if B == 1:
            beta_b = 1.0 / (1.0 + self.bb)
        else:
            bb = self.bb + self.bb_step * np.arange(B)
            beta_b = float(-np.expm1(np.log1p(-1.0 / (1.0 + bb)).sum()))  # 1 - prod(1 - beta_i)
            beta_b = min(beta_b, 1.0 - 1e-12)                               # keeps rho > 0
        mu_old = self.mu
        mu_new = self._sa_minibatch(X, beta_b)
        bb_first = self.bb
        self.bb += self.bb_step * B
        self.n_level += B
        move = float(self.divergence(mu_old, mu_new).max())
        ratio = 1.0 if B == 1 else beta_b * (1.0 + bb_first)  # beta_B / beta_first
        if move < self.conv_tol * self.T * (1.0 + self.bb_init) / (1.0 + self.bb) * ratio:
            self.conv_hits += 1
        if self._level_over():
            events.extend(self._end_level())
        return events

    def _sa_minibatch(self, X: np.ndarray, beta: float) -> np.ndarray:
        """rho, sigma <- (1 - beta) (rho, sigma) + beta (batch means of p, x p); mu = sigma / rho."""
        inv_t = 1.0 / self.T
        if self.divergence_name == "euclidean" and X.shape[0] > 1:
            # -d(x, mu_k) / T + log rho_k up to a per-row constant (||x||^2 cancels in the
            # normalisation): one (B, d) x (d, K) product. B = 1 keeps update's arithmetic.
            mu = self.mu
            with np.errstate(divide="ignore"):
                s = X @ (mu.T * (2.0 * inv_t)) + (np.log(self.rho) - (mu * mu).sum(axis=1) * inv_t)
            s -= s.max(axis=1, keepdims=True)
            g = np.exp(s, out=s)
        else:
            d = self.divergence.pairwise(X, self.mu)                    # (B, K)
            g = np.exp((d.min(axis=1, keepdims=True) - d) * inv_t)
            g *= self.rho
        w = g * (beta / (X.shape[0] * g.sum(axis=1, keepdims=True)))  # beta p(mu_k|x_b) / B
        self.rho *= 1.0 - beta
        self.rho += w.sum(axis=0)
        self.sigma *= 1.0 - beta
        self.sigma += w.T @ X
        self.mu = self.sigma / self.rho[:, None]
        return self.mu

    def _level_over(self) -> bool:
        """Whether the current temperature level has converged (module docstring)."""
        return self.conv_hits >= self.conv_count or (
            self.max_level_steps is not None and self.n_level >= self.max_level_steps)

    def _track(self, row: np.ndarray) -> None:
        """After annealing: the same soft SA update at the final temperature with the
        constant step ``track_step`` (no splits, merges or prunes), so the codebook follows
        a visitation distribution that keeps changing (a learner's state distribution does)."""
        self.n_samples += 1
        self.divergence.observe(row)
        if self.update_mode == "batch":
            self._sa_batch(row, self.track_step)
        else:
            self._sa_sequential(row, self.track_step)

    def distortion(self, x: np.ndarray) -> float:
        """Mean hard distortion ``mean_n min_k d(x_n, mu_k)`` over states x (n, d)."""
        x = np.atleast_2d(self._check_x(x))
        return float(self.divergence.pairwise(x, self.mu).min(axis=1).mean())

    def get_params(self) -> dict:
        return {
            "dim": self.dim, "K_max": self.K_max, "T_max": self.T_max, "T_min": self.T_min,
            "gamma": self.gamma, "gamma_schedule": list(self.gamma_schedule),
            "divergence": self.divergence_name, "divergence_params": self.divergence_params,
            "perturb": self.perturb, "merge_threshold": self.merge_threshold,
            "prune_threshold": self.prune_threshold, "conv_tol": self.conv_tol,
            "conv_count": self.conv_count, "bb_init": self.bb_init, "bb_step": self.bb_step,
            "max_level_steps": self.max_level_steps, "update_mode": self.update_mode,
            "init_codevector": self.init_codevector, "track_step": self.track_step,
            "track_temperature": self.track_temperature,
        }

    _SCALARS = ("T", "level", "n_level", "bb", "conv_hits", "perturbed", "done", "initialized", "n_samples")

    def get_state(self):
        state = {"mu": self.mu.copy(), "rho": self.rho.copy(), "sigma": self.sigma.copy(),
                 "history": np.array(self.history, dtype=float).reshape(-1, 3)}
        for name in self._SCALARS:
            state[name] = np.array(getattr(self, name))
        for k, v in self.divergence.get_state().items():
            state[f"div_{k}"] = v
        return state

    def set_state(self, state):
        super().set_state(state)
        self.rho = np.asarray(state["rho"], dtype=float).copy()
        self.sigma = np.asarray(state["sigma"], dtype=float).copy()
        if self.rho.shape != (self.K,) or self.sigma.shape != self.mu.shape:
            raise AgentConfigError("oda state: rho / sigma do not match mu")
        self.history = [(int(a), float(b), int(c)) for a, b, c in np.asarray(state["history"])]
        for name in self._SCALARS:
            cur = getattr(self, name)
            setattr(self, name, type(cur)(np.asarray(state[name]).item()))
        self.divergence.set_state({k[4:]: v for k, v in state.items() if k.startswith("div_")})
