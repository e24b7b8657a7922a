"""Value-aware ODA (``voda``): annealing whose bifurcations go where the value changes.

Plain ODA (``oda.py``) duplicates every codevector at the start of each temperature level
and lets the distortion decide which pairs separate. On a learner's state stream that spends
the codebook on the densely visited start region and leaves a rack gap to one or two cells
(``benchmarks/results/grid_vs_oda/discussion.md``). This quantizer keeps ODA's machinery
(K starts at 1, Gibbs association and SA updates at temperature T, duplication and merge of
pairs that did not separate, pruning, T_max -> T_min) and adds three mechanisms, each a
switch so that it can be ablated; with all three off it is ``ODAQuantizer`` number for
number.

The agent reports every transition's TD error through ``observe_td(x, k, a, td)`` (k is the
codevector the agent used for x). Per codevector k, action a and candidate direction u_j
(the coordinate axes and, up to d = 4, the diagonals of pairs of axes) the quantizer keeps
exponentially forgotten sums of TD errors on the two sides of the hyperplane through mu_k
perpendicular to u_j (window ``stats_window`` samples of that cell).

1. **Value-gated bifurcation** (``split_test``). A cell is *value-inhomogeneous* when its
   TD errors depend on the side: per direction j, the between-side sum of squares over the
   actions, B_j, against the within-side one, W_j, gives F_j = (B_j / m) / (W_j / (n - 2m))
   (m actions with data, n samples); the cell qualifies when max_j F_j >= ``split_min_f``,
   the RMS between-side difference sqrt(B_j / n) >= ``split_min_diff`` (reward units), and
   both sides hold >= ``split_min_samples`` samples, and the cell's states spread at least
   ``split_min_size`` (standard deviation along u_j, state units) so that cells do not
   shrink below what one decision can resolve. At the start of a level only such
   codevectors are duplicated, the copy displaced by ``perturb * sqrt(T)`` along the best
   direction (ODA displaces every codevector in a random direction); whether the pair
   separates is still decided by annealing at T, and pairs that did not are merged back.
   Residuals are centred per (k, a) by Q-learning itself (Q[k, a] tracks the mean target),
   so a side effect means the value varies inside the cell, not that one action is worse.
2. **Paced annealing** (``pace``). A level ends when Q on the current partition has settled:
   after ``min_level_steps`` quantizer samples, once the mean |TD| of the last block of
   ``pace_block`` reported transitions is no lower than ``1 - pace_tol`` times that of the
   block before it (or after ``max_level_steps`` samples, as in ODA). Plain ODA's
   fixed-length levels end annealing after about 12k decisions on 'thesis'.
3. **Refinement after annealing** (``refine_every``). When annealing is done the codebook is
   frozen as in ODA, but every ``refine_every`` reported transitions the value test runs
   again and splits qualifying cells in place: with c the centroid and s the standard
   deviation of the cell's recent states along u, the children sit at c -+ 0.8 s u (about
   the two halves' centroids), so the new boundary is the hyperplane through c; until K_max.

4. **Loop splits** (``split_at``, called by ``HybridQAgent`` with ``loop_split``). When
   the greedy policy of the frozen codebook cycles (the robot is back within a tolerance of
   where it was p <= ``loop_window`` decisions ago, every one of those decisions greedy), the
   agent hands over the p states of the cycle; each one farther than ``loop_min_sep``
   (state units) from every codevector becomes a codevector, a ``Split`` child of its
   nearest one (it copies that row of Q), until K_max. A cycle of an aggregated greedy
   policy means the states near a cell boundary need another action than the bulk of
   their cells, whose values prop the cycle up through one-step bootstrapping; after the
   split the cycle's states have cells of their own, whose values the cycle no longer
   supports, so Q-learning finds the way out (resolution where the greedy action is wrong,
   in the spirit of policy-disagreement splits, Munos & Moore 2002). The budget is split:
   at most ``loop_reserve`` loop splits in all, and novelty growth stops ``loop_reserve``
   codevectors short of K_max (its "auto" radius covers the box with K_max - loop_reserve
   codevectors), so that the cycles found late in training still have room.

5. **Explored-space relaxation** (``relax_every``). Every ``relax_every`` reported
   transitions after annealing, one damped Lloyd step moves each codevector towards the
   centroid of the *explored ground* of its cell: the states seen so far are binned on a
   grid of ``relax_bin`` (state units) over the agent's state box, every visited bin
   counts once, at the mean of the states seen in it, however often it was visited, and
   mu_k += ``relax_step`` (c_k - mu_k), c_k the mean of the bin points nearest to mu_k
   (cells without one stay). K does not change and no event is emitted; Q rows stay with
   their codevectors. Novelty growth leaves each codevector at the first state of a region
   explored, so its cells differ in size by a factor of about four; ODA's own tracking
   (``track_step``) follows the visit density and rebuilds plain ODA's allocation
   (``benchmarks/results/grid_vs_oda_2000ep/tuning.md``, candidates 27-28). The
   relaxation instead tends to a centroidal Voronoi tessellation of the ground the robot
   has reached: cells of equal area there, none spent inside a shelf or beyond a wall.
   With ``relax_until`` = n > 0 the relaxations stop for good once the quantizer has had n
   reported transitions (the codebook is then frozen as after plain annealing): cells
   that keep moving under a greedy policy late in training can open cycles in it
   (candidate 29 in ``tuning.md``). With ``relax_fill``, a relaxation first spends one
   codevector of the growth budget, if any is left, on the worst-covered point of the
   explored ground, when it lies farther than half the novelty radius from every
   codevector: a ``Split`` child of its nearest one (it copies that Q row: the ground is
   explored, unlike novelty growth's). Novelty growth alone stops where K_max cells would
   cover the whole box, so on a hall whose reachable ground is a fraction f of the box it
   ends near f K_max codevectors.

Statistics follow the structural events: a split resets the parent's and gives the child
empty ones, a merge adds them, a prune drops them. Units: TD errors in reward units; the
state space is the quantizer's (the agent's features).
"""

from __future__ import annotations

import numpy as np

from ..errors import (AgentConfigError, check_bool, check_in_unit_interval, check_int,
                      check_nonnegative, check_positive)
from .base import Event, Grow, Merge, Prune, Split
from .ground import ExploredGround, state_box
from .oda import ODAQuantizer

__all__ = ["ValueAwareODAQuantizer", "split_directions"]


def split_directions(dim: int) -> np.ndarray:
    """Candidate split directions, unit vectors (J, dim): the axes, and for dim <= 4 the
    diagonals (e_i + e_j)/sqrt 2 and (e_i - e_j)/sqrt 2 of every pair of axes."""
    dirs = [row for row in np.eye(dim)]
    if dim <= 4:
        for i in range(dim):
            for j in range(i + 1, dim):
                for sign in (1.0, -1.0):
                    v = np.zeros(dim)
                    v[i], v[j] = 1.0, sign
                    dirs.append(v / np.sqrt(2.0))
    return np.array(dirs)


class ValueAwareODAQuantizer(ODAQuantizer):
    """ODA with value-gated bifurcation, paced annealing and refinement (module docstring).

    Parameters: every ``ODAQuantizer`` parameter, plus

    split_test : bool           value-gated bifurcation (default True)
    split_min_samples : int     samples needed on each side of a split (default 20)
    split_min_f : float         F statistic of the side effect (default 8.0)
    split_min_diff : float      RMS between-side TD difference [reward units] (default 2.0)
    split_min_size : float      minimum spread of a cell's states along the split [state units]
    stats_window : int          forgetting window of the TD statistics per cell [samples]
    pace : bool                 levels end when Q has settled (default True)
    pace_block : int            reported transitions per |TD| block (default 500)
    pace_tol : float in [0, 1)  relative decrease of mean |TD| that still counts as settled
    min_level_steps : int       quantizer samples before a paced level may end (default 500)
    refine_every : int >= 0     value splits after annealing every n transitions (0: never)
    novelty_radius : float | "auto"   novelty growth radius [state units] (0: no growth)
    anneal_K_max : int | None   codevectors ODA's annealing may create (None: K_max)
    loop_reserve : int >= 0     codevectors novelty growth leaves for loop splits (default 0)
    loop_min_sep : float        least distance of a loop-split codevector to every other
                                one [state units] (default 0.5)
    relax_every : int >= 0      explored-space relaxation every n reported transitions after
                                annealing (0: never; mechanism 5)
    relax_bin : float > 0       bin width of the explored-ground grid [state units] (default 0.5)
    relax_step : float in (0, 1]  fraction of the way to the centroid per relaxation (default 1)
    relax_fill : bool           each relaxation may add one codevector (mechanism 5; default False)
    relax_until : int >= 0      no relaxation after this many reported transitions (0: no end)
    """

    name = "voda"

    def __init__(self, dim, K_max=64, T_max=9.0, T_min=1e-3, gamma=0.8, gamma_schedule=(),
                 divergence="euclidean", divergence_params=None, perturb=0.1, merge_threshold=0.5,
                 prune_threshold=1e-4, conv_tol=0.01, conv_count=5, bb_init=0.9, bb_step=0.9,
                 max_level_steps=None, update_mode="batch", init_codevector=None,
                 track_step=0.0, track_temperature=None, split_test=True, split_min_samples=20, split_min_f=8.0,
                 split_min_diff=2.0, split_min_size=0.5, stats_window=2000, pace=True, pace_block=500, pace_tol=0.05,
                 min_level_steps=500, refine_every=0, novelty_radius=0.0, anneal_K_max=None,
                 loop_reserve=0, loop_min_sep=0.5, relax_every=0, relax_bin=0.5, relax_step=1.0,
                 relax_fill=False, relax_until=0,
                 seed=0):
        super().__init__(dim, K_max=K_max, T_max=T_max, T_min=T_min, gamma=gamma,
                         gamma_schedule=gamma_schedule, divergence=divergence,
                         divergence_params=divergence_params, perturb=perturb,
                         merge_threshold=merge_threshold, prune_threshold=prune_threshold,
                         conv_tol=conv_tol, conv_count=conv_count, bb_init=bb_init,
                         bb_step=bb_step, max_level_steps=max_level_steps,
                         update_mode=update_mode, init_codevector=init_codevector,
                         track_step=track_step, track_temperature=track_temperature, seed=seed)
        self.split_test, self.pace = check_bool("split_test", split_test), check_bool("pace", pace)
        self.split_min_samples = check_int("split_min_samples", split_min_samples, minimum=1)
        self.split_min_f = check_nonnegative("split_min_f", split_min_f)
        self.split_min_diff = check_nonnegative("split_min_diff", split_min_diff)
        self.split_min_size = check_nonnegative("split_min_size", split_min_size)
        self.stats_window = check_int("stats_window", stats_window, minimum=1)
        self.pace_block = check_int("pace_block", pace_block, minimum=1)
        self.pace_tol = check_in_unit_interval("pace_tol", pace_tol, allow_zero=True)
        if self.pace_tol >= 1.0:
            raise AgentConfigError(f"pace_tol must lie in [0, 1), got {pace_tol!r}")
        self.min_level_steps = check_int("min_level_steps", min_level_steps, minimum=1)
        self.refine_every = check_int("refine_every", refine_every, minimum=0)
        if novelty_radius == "auto":
            self.novelty_radius, self._radius = "auto", None  # resolved by bind()
        else:
            self.novelty_radius = check_nonnegative("novelty_radius", novelty_radius)
            self._radius = self.novelty_radius
        if anneal_K_max is None:
            self.anneal_K_max = None
        else:
            self.anneal_K_max = check_int("anneal_K_max", anneal_K_max, minimum=1)
            if self.anneal_K_max > self.K_max:
                raise AgentConfigError(f"anneal_K_max must be <= K_max={self.K_max}, got {anneal_K_max!r}")
        self.loop_reserve = check_int("loop_reserve", loop_reserve, minimum=0)
        if self.loop_reserve >= self.K_max:
            raise AgentConfigError(f"loop_reserve must be < K_max={self.K_max}, got {loop_reserve!r}")
        self.loop_min_sep = check_nonnegative("loop_min_sep", loop_min_sep)
        self.n_loop_splits = 0
        self._novel: np.ndarray | None = None  # a state waiting for its own codevector
        self._novel_batch = np.zeros((0, self.dim))  # candidates of observe_td_batch (m, d)
        if self.track_step > 0 and self.refine_every:
            raise AgentConfigError("track_step > 0 and refine_every > 0 exclude each other "
                                   "(refinement splits a frozen codebook)")
        self.relax_every = check_int("relax_every", relax_every, minimum=0)
        self.relax_bin = check_positive("relax_bin", relax_bin)
        self.relax_step = check_in_unit_interval("relax_step", relax_step)
        self.relax_fill = check_bool("relax_fill", relax_fill)
        self.relax_until = check_int("relax_until", relax_until, minimum=0)
        if (self.relax_fill or self.relax_until) and not self.relax_every:
            raise AgentConfigError("relax_fill / relax_until need relax_every > 0 (they belong to the relaxation)")
        if self.relax_every and (self.track_step > 0 or self.refine_every):
            raise AgentConfigError("relax_every > 0 excludes track_step > 0 and refine_every > 0 "
                                   "(each moves or splits the codebook after annealing its own way)")
        self._since_relax, self.n_relax = 0, 0
        self._ground: ExploredGround | None = None  # built by bind() when relaxing
        self.directions = split_directions(self.dim)
        self._decay = 1.0 - 1.0 / self.stats_window
        self.n_actions = 0
        self._n = np.zeros((self.K, 0, len(self.directions), 2))  # decayed counts (K, A, J, 2)
        self._s = np.zeros_like(self._n)                            # decayed TD sums
        self._ss = np.zeros((self.K, 0))                            # decayed TD squares (K, A)
        self._p = np.zeros((self.K, len(self.directions), 3))      # decayed n, sum, sum sq of (x-mu).u_j
        # pacing: |TD| of the current block, the previous block's mean, and the verdict
        self._blk_sum, self._blk_n, self._prev_blk, self._settled = 0.0, 0, -1.0, False
        self._since_refine = 0
        self.n_td = 0

    # ------------------------------------------------------------------ TD statistics
    def bind(self, n_actions: int, low=None, high=None) -> None:
        """Called once by the agent that owns the quantizer: size the per-action statistics
        and, for ``novelty_radius="auto"``, resolve the radius from the state box [low, high]
        (the agent's feature space): the covering radius at which K_max codevectors would
        cover the whole box, sqrt(2 V / (3 sqrt(3) K_g)) for d = 2 (hexagonal covering) and
        (sqrt(d) / 2) (V / K_g)^(1/d) otherwise (cubic cells), V the box volume, K_g =
        K_max - loop_reserve the growth budget."""
        if self.novelty_radius == "auto":
            lo, hi = state_box("novelty_radius='auto'", self.dim, low, high)
            volume = float(np.prod(hi - lo))
            budget = self._growth_budget()
            if self.dim == 2:
                self._radius = float(np.sqrt(2.0 * volume / (3.0 * np.sqrt(3.0) * budget)))
            else:
                self._radius = float(np.sqrt(self.dim) / 2.0 * (volume / budget) ** (1.0 / self.dim))
        if self.relax_every:
            lo, hi = state_box("relax_every > 0", self.dim, low, high)
            if self._ground is None or not self._ground.covers(lo, hi):
                self._ground = ExploredGround(lo, hi, self.relax_bin, "relax_bin")
        n_actions = check_int("n_actions", n_actions, minimum=1)
        if n_actions != self.n_actions:
            self.n_actions = n_actions
            J = len(self.directions)
            self._n = np.zeros((self.K, n_actions, J, 2))
            self._s = np.zeros((self.K, n_actions, J, 2))
            self._ss = np.zeros((self.K, n_actions))
            self._p = np.zeros((self.K, J, 3))

    def ground_points(self) -> np.ndarray:
        """The explored ground (M, d): one point per visited bin, the mean of its states
        (`ExploredGround`; empty without relaxation)."""
        return np.zeros((0, self.dim)) if self._ground is None else self._ground.points()

    def _relax(self) -> list[Event]:
        """One damped Lloyd step over the explored ground, after the fill (mechanism 5)."""
        pts = self.ground_points()
        if not len(pts):
            return []
        events: list[Event] = []
        d = self.divergence.pairwise(pts, self.mu)                              # (M, K)
        if self.relax_fill and self.K < self._growth_budget() and self._radius:
            worst = int(d.min(axis=1).argmax())
            if float(d[worst].min()) > 0.25 * self._radius ** 2:
                events.append(self._add_codevector(pts[worst], int(d[worst].argmin()), Split))
                d = self.divergence.pairwise(pts, self.mu)
        owner = d.argmin(axis=1)
        count = np.bincount(owner, minlength=self.K).astype(float)
        has = count > 0
        centre = np.stack([np.bincount(owner, weights=pts[:, j], minlength=self.K)
                           for j in range(self.dim)], axis=1)[has] / count[has][:, None]
        self.mu[has] += self.relax_step * (centre - self.mu[has])
        self.sigma = self.mu * self.rho[:, None]
        self.n_relax += 1
        return events

    @property
    def relaxing(self) -> bool:
        """Whether explored-space relaxations may still move the codebook (mechanism 5)."""
        return bool(self.relax_every) and not (self.relax_until and self.n_td >= self.relax_until)

    def _relax_due(self) -> list[Event]:
        if self.relaxing and self.done and self._since_relax >= self.relax_every:
            self._since_relax = 0
            return self._relax()
        return []

    def observe_td(self, x: np.ndarray, k: int, a: int, td: float) -> None:
        """Record the TD error ``td`` of action ``a`` from state ``x`` (d,) in cell ``k``."""
        if self.n_actions == 0:
            raise AgentConfigError("voda: bind(n_actions, ...) must be called before observe_td")
        self.n_td += 1
        self._since_refine += 1
        if self.relax_every:
            self._since_relax += 1
            self._ground.add(np.asarray(x, dtype=float)[None, :])
        if self._radius and self._novel is None:
            d2 = float(((x - self.mu[k]) ** 2).sum())
            if d2 > self._radius ** 2:
                self._novel = np.array(x, dtype=float)
        if self.split_test or self.refine_every:
            lam = self._decay
            self._n[k] *= lam
            self._s[k] *= lam
            self._ss[k] *= lam
            self._p[k] *= lam
            proj = self.directions @ (x - self.mu[k])
            self._p[k, :, 0] += 1.0
            self._p[k, :, 1] += proj
            self._p[k, :, 2] += proj * proj
            side = (proj > 0.0).astype(np.intp)
            j = np.arange(len(self.directions))
            self._n[k, a, j, side] += 1.0
            self._s[k, a, j, side] += td
            self._ss[k, a] += td * td
        if self.pace:
            self._blk_sum += abs(td)
            self._blk_n += 1
            if self._blk_n >= self.pace_block:
                mean = self._blk_sum / self._blk_n
                if self._prev_blk >= 0.0:
                    self._settled = mean >= (1.0 - self.pace_tol) * self._prev_blk
                self._prev_blk, self._blk_sum, self._blk_n = mean, 0.0, 0

    def observe_td_batch(self, X: np.ndarray, k: np.ndarray, a: np.ndarray, td: np.ndarray) -> None:
        """``observe_td`` for B transitions at once: states X (B, d) in cells k (B,), actions
        a (B,), TD errors td (B,) [reward units], in batch order.

        The forgetting statistics and the pacing blocks equal B calls of ``observe_td`` in
        that order (a sample followed by m later samples of its cell is weighted
        ``(1 - 1/stats_window)^m``; blocks close at the same transitions), as long as the
        codebook does not change inside the batch (it does not: the agent calls this before
        ``update_batch``). Novelty differs on purpose: every state farther than the novelty
        radius from its codevector becomes a candidate (``observe_td`` keeps one pending
        state), and ``update_batch`` grows one codevector per candidate still farther than
        the radius from every codevector, in order (see `update_batch`).
        """
        if self.n_actions == 0:
            raise AgentConfigError("voda: bind(n_actions, ...) must be called before observe_td_batch")
        X = np.asarray(X, dtype=float)
        k = np.asarray(k, dtype=np.intp)
        a = np.asarray(a, dtype=np.intp)
        td = np.asarray(td, dtype=float)
        B = X.shape[0]
        if B == 0:
            return
        self.n_td += B
        self._since_refine += B
        if self.relax_every:
            self._since_relax += B
            self._ground.add(X)
        diff = X - self.mu[k]                                                  # (B, d)
        if self._radius:
            far = (diff * diff).sum(axis=1) > self._radius ** 2
            if far.any():
                self._novel_batch = np.concatenate([self._novel_batch, X[far]])
        if self.split_test or self.refine_every:
            # weight lam^m of a transition followed by m later ones of its cell
            order = np.argsort(k, kind="stable")
            ks = k[order]
            last = np.searchsorted(ks, ks, side="right")   # one past each cell's last row
            later = np.empty(B, dtype=np.intp)
            later[order] = last - 1 - np.arange(B)
            wt = self._decay ** later                                          # (B,)
            cells, counts = np.unique(k, return_counts=True)
            fade = self._decay ** counts
            self._n[cells] *= fade[:, None, None, None]
            self._s[cells] *= fade[:, None, None, None]
            self._ss[cells] *= fade[:, None]
            self._p[cells] *= fade[:, None, None]
            proj = diff @ self.directions.T                                    # (B, J)
            J = len(self.directions)
            jj = np.broadcast_to(np.arange(J), (B, J))
            np.add.at(self._p, (k[:, None], jj, 0), np.broadcast_to(wt[:, None], (B, J)))
            np.add.at(self._p, (k[:, None], jj, 1), wt[:, None] * proj)
            np.add.at(self._p, (k[:, None], jj, 2), wt[:, None] * proj * proj)
            side = (proj > 0.0).astype(np.intp)
            kk, aa = k[:, None], a[:, None]
            np.add.at(self._n, (kk, aa, jj, side), np.broadcast_to(wt[:, None], (B, J)))
            np.add.at(self._s, (kk, aa, jj, side), (wt * td)[:, None] * np.ones(J))
            np.add.at(self._ss, (k, a), wt * td * td)
        if self.pace:
            absd = np.abs(td)
            i = 0
            while i < B:  # one pass per pacing block the batch touches
                take = min(self.pace_block - self._blk_n, B - i)
                self._blk_sum += float(absd[i:i + take].sum())
                self._blk_n += take
                i += take
                if self._blk_n >= self.pace_block:
                    mean = self._blk_sum / self._blk_n
                    if self._prev_blk >= 0.0:
                        self._settled = mean >= (1.0 - self.pace_tol) * self._prev_blk
                    self._prev_blk, self._blk_sum, self._blk_n = mean, 0.0, 0

    def split_scores(self) -> tuple[np.ndarray, np.ndarray]:
        """(qualifies (K,) bool, best direction index (K,)) of the value test (docstring)."""
        n, s = self._n, self._s
        if n.shape[1] == 0:
            return np.zeros(self.K, dtype=bool), np.zeros(self.K, dtype=np.intp)
        with np.errstate(invalid="ignore", divide="ignore"):
            side_ss = np.where(n > 0, s * s / n, 0.0).sum(axis=(1, 3))           # (K, J)
            n_ka = n.sum(axis=3)                                                  # (K, A, J)
            s_ka = s.sum(axis=3)
            pooled = np.where(n_ka > 0, s_ka * s_ka / n_ka, 0.0).sum(axis=1)     # (K, J)
            between = np.maximum(side_ss - pooled, 0.0)
            total_ss = self._ss.sum(axis=1)[:, None]                              # (K, 1)
            within = np.maximum(total_ss - side_ss, 1e-12)
            m = np.maximum((n_ka > 0).sum(axis=1), 1)                             # actions with data
            n_tot = n_ka.sum(axis=1)                                              # (K, J)
            dof = np.maximum(n_tot - 2 * m, 1.0)
            f = (between / m) / (within / dof)
            rms = np.sqrt(between / np.maximum(n_tot, 1e-12))
        min_side = n.sum(axis=1).min(axis=2)                                      # (K, J)
        ok = (min_side >= self.split_min_samples) & (f >= self.split_min_f) & (rms >= self.split_min_diff)
        ok &= self.spread() >= self.split_min_size
        score = np.where(ok, f, -np.inf)
        best = np.argmax(score, axis=1)
        return ok.any(axis=1), best

    def spread(self) -> np.ndarray:
        """Standard deviation (K, J) of each cell's recent states along each direction."""
        n, s1, s2 = self._p[..., 0], self._p[..., 1], self._p[..., 2]
        with np.errstate(invalid="ignore", divide="ignore"):
            var = np.where(n > 0, s2 / n - (s1 / np.maximum(n, 1e-12)) ** 2, 0.0)
        return np.sqrt(np.maximum(var, 0.0))

    _STATS = ("_n", "_s", "_ss", "_p")

    def _follow(self, events: list[Event]) -> None:
        """Apply structural events to the TD statistics (module docstring)."""
        if self.n_actions == 0:
            return
        for ev in events:
            if isinstance(ev, (Split, Grow)):
                for name in self._STATS:
                    arr = getattr(self, name)
                    arr[ev.parent] = 0.0
                    setattr(self, name, np.concatenate([arr, np.zeros_like(arr[:1])]))
            elif isinstance(ev, Merge):
                for name in self._STATS:
                    arr = getattr(self, name)
                    arr[ev.keep] += arr[ev.removed]
                    setattr(self, name, np.delete(arr, ev.removed, axis=0))
            elif isinstance(ev, Prune):
                for name in self._STATS:
                    setattr(self, name, np.delete(getattr(self, name), ev.removed, axis=0))

    # ------------------------------------------------------------------ annealing hooks
    def _perturb(self) -> list[Event]:
        if not self.split_test:
            events = super()._perturb()
            self._follow(events)
            self._reset_pace()
            return events
        qualifies, best = self.split_scores()
        parents = np.flatnonzero(qualifies)[: max(0, self._anneal_budget() - self.K)]
        events: list[Event] = []
        if parents.size:
            scale = self.perturb * np.sqrt(self.T) * self.divergence.scale(self.dim)
            events = self._duplicate(parents, scale * self.directions[best[parents]])
        self._start_level()
        self._follow(events)
        self._reset_pace()
        return events

    def _anneal_budget(self) -> int:
        return self.K_max if self.anneal_K_max is None else self.anneal_K_max

    def _reset_pace(self) -> None:
        self._blk_sum, self._blk_n, self._prev_blk, self._settled = 0.0, 0, -1.0, False

    def _end_level(self) -> list[Event]:
        events = super()._end_level()
        self._follow(events)
        return events

    def _level_over(self) -> bool:
        if not self.pace:
            return super()._level_over()
        if self.max_level_steps is not None and self.n_level >= self.max_level_steps:
            return True
        return self.n_level >= self.min_level_steps and self._settled

    def update(self, x, step_size=None) -> list[Event]:
        events = super().update(x, step_size)
        if self._novel is not None and self.K < self._growth_budget() and self.initialized:
            events.extend(self._grow(self._novel))
            self._novel = None
        if self.done and self.refine_every and self._since_refine >= self.refine_every:
            self._since_refine = 0
            events.extend(self._refine())
        events.extend(self._relax_due())
        return events

    def update_batch(self, X, step_size=None) -> list[Event]:
        """ODA's mini-batch step (`ODAQuantizer.update_batch`) with this quantizer's
        bifurcation, pacing and merge hooks, then novelty growth per state: each pending
        candidate (from ``observe_td_batch``, and the one of ``observe_td`` if any), in
        order, gets its own codevector if it is still farther than the novelty radius from
        every codevector (those grown before it in this call included), until K_max; then
        the refinement test and the relaxation as in ``update``. Returns the events in order."""
        events = super().update_batch(X, step_size)
        events.extend(self._grow_pending())
        if self.done and self.refine_every and self._since_refine >= self.refine_every:
            self._since_refine = 0
            events.extend(self._refine())
        events.extend(self._relax_due())
        return events

    def _grow_pending(self) -> list[Event]:
        """Grow the pending novel states that are still novel (`update_batch`)."""
        cand = self._novel_batch
        if self._novel is not None:
            cand = np.concatenate([self._novel[None, :], cand])
            self._novel = None
        self._novel_batch = np.zeros((0, self.dim))
        events: list[Event] = []
        budget = self._growth_budget()
        if not len(cand) or not self.initialized or self.K >= budget or not self._radius:
            return events
        r2 = self._radius ** 2
        d2 = self.divergence.pairwise(cand, self.mu).min(axis=1)
        for x in cand[d2 > r2]:
            if self.K >= budget:
                break
            if float(self.divergence.one_to_many(x, self.mu).min()) > r2:
                events.extend(self._grow(x))
        return events

    def _growth_budget(self) -> int:
        return self.K_max - self.loop_reserve

    @property
    def frozen(self) -> bool:
        """Whether the codevectors have stopped moving (annealing done, no tracking, no
        relaxation): the only codebook ``split_at`` splits."""
        return bool(self.done) and self.track_step <= 0.0 and not self.relaxing

    def split_at(self, X: np.ndarray) -> list[Event]:
        """Loop splits (mechanism 4): each state of X (m, d), in order, that lies farther
        than ``loop_min_sep`` from every codevector (those added before it included) becomes
        a codevector, a ``Split`` child of the cell it lay in before the call, until K_max or until
        ``loop_reserve`` loop splits have been made in all. Only a frozen
        codebook (annealing done, no tracking) is split; otherwise nothing happens.
        Returns the events."""
        X = np.asarray(X, dtype=float).reshape(-1, self.dim)
        events: list[Event] = []
        if not self.frozen or not np.isfinite(X).all():
            return events
        sep2 = self.loop_min_sep ** 2
        K0 = self.K  # parents are cells of the codebook before this call
        for x in X:
            if self.K >= self.K_max or self.n_loop_splits >= self.loop_reserve:
                break
            d = self.divergence.one_to_many(x, self.mu)
            if float(d.min()) <= sep2:
                continue
            events.append(self._add_codevector(x, int(d[:K0].argmin()), Split))
            self.n_loop_splits += 1
        return events

    def _grow(self, x: np.ndarray) -> list[Event]:
        """A codevector at a state farther than the novelty radius from its nearest one."""
        return [self._add_codevector(x, int(self.divergence.one_to_many(x, self.mu).argmin()), Grow)]

    def _add_codevector(self, x: np.ndarray, parent: int, event: type) -> Event:
        """Append a codevector at x that takes half of ``parent``'s mass rho; the TD
        statistics follow. Returns ``event(parent, new index)`` (Grow or Split: what the
        Q-table does with the new row)."""
        self.rho[parent] *= 0.5
        self.mu = np.vstack([self.mu, x[None, :]])
        self.rho = np.append(self.rho, self.rho[parent])
        self.sigma = self.mu * self.rho[:, None]
        ev = event(parent, self.K - 1)
        self._follow([ev])
        return ev

    def _refine(self) -> list[Event]:
        """Split value-inhomogeneous cells of the frozen codebook in place (mechanism 3)."""
        room = self.K_max - self.K
        if room <= 0:
            return []
        qualifies, best = self.split_scores()
        parents = np.flatnonzero(qualifies)[:room]
        spread = self.spread()
        events: list[Event] = []
        for p in parents:
            p = int(p)
            j = best[p]
            n, s1 = self._p[p, j, 0], self._p[p, j, 1]
            u = self.directions[j]
            centre = self.mu[p] + (s1 / n) * u
            offset = 0.8 * spread[p, j] * u
            self.mu[p] = centre - offset
            self.rho[p] *= 0.5
            self.mu = np.vstack([self.mu, centre + offset])
            self.rho = np.append(self.rho, self.rho[p])
            ev = Split(p, self.K - 1)
            events.append(ev)
            self._follow([ev])
        self.sigma = self.mu * self.rho[:, None]
        return events

    # ------------------------------------------------------------------ persistence
    def get_params(self) -> dict:
        params = super().get_params()
        params.update(split_test=self.split_test, split_min_samples=self.split_min_samples,
                      split_min_f=self.split_min_f, split_min_diff=self.split_min_diff,
                      split_min_size=self.split_min_size,
                      stats_window=self.stats_window, pace=self.pace, pace_block=self.pace_block,
                      pace_tol=self.pace_tol, min_level_steps=self.min_level_steps,
                      refine_every=self.refine_every, novelty_radius=self.novelty_radius,
                      anneal_K_max=self.anneal_K_max, loop_reserve=self.loop_reserve,
                      loop_min_sep=self.loop_min_sep, relax_every=self.relax_every,
                      relax_bin=self.relax_bin, relax_step=self.relax_step,
                      relax_fill=self.relax_fill, relax_until=self.relax_until)
        return params

    _VODA_SCALARS = ("_blk_sum", "_blk_n", "_prev_blk", "_settled", "_since_refine", "n_td", "n_actions",
                     "n_loop_splits", "_since_relax", "n_relax")
    _SCALARS_ADDED_LATER = ("n_loop_splits", "_since_relax", "n_relax")  # 0 in older checkpoints

    def get_state(self):
        state = super().get_state()
        state.update({"td_n": self._n.copy(), "td_s": self._s.copy(), "td_ss": self._ss.copy(),
                      "td_p": self._p.copy(),
                      "novel": np.zeros((0, self.dim)) if self._novel is None else self._novel[None, :],
                      "novel_batch": self._novel_batch.copy()})
        if self._ground is not None:
            state.update(self._ground.get_state())
        for name in self._VODA_SCALARS:
            state[name.lstrip("_")] = np.array(getattr(self, name))
        return state

    def set_state(self, state):
        super().set_state(state)
        for name in self._VODA_SCALARS:
            if name in self._SCALARS_ADDED_LATER and name.lstrip("_") not in state:
                setattr(self, name, 0)
                continue
            cur = getattr(self, name)
            setattr(self, name, type(cur)(np.asarray(state[name.lstrip("_")]).item()))
        n, s, ss, p = (np.asarray(state[k], dtype=float) for k in ("td_n", "td_s", "td_ss", "td_p"))
        J = len(self.directions)
        if (n.shape != (self.K, self.n_actions, J, 2) or s.shape != n.shape
                or ss.shape != (self.K, self.n_actions) or p.shape != (self.K, J, 3)):
            raise AgentConfigError("voda state: TD statistics do not match K, the actions or the directions")
        self._n, self._s, self._ss, self._p = n.copy(), s.copy(), ss.copy(), p.copy()
        novel = np.asarray(state.get("novel", np.zeros((0, self.dim))), dtype=float)
        if novel.ndim != 2 or novel.shape[0] > 1 or novel.shape[1] != self.dim:
            raise AgentConfigError(f"voda state: novel has shape {novel.shape}, expected (0 or 1, {self.dim})")
        self._novel = novel[0].copy() if len(novel) else None
        pending = np.asarray(state.get("novel_batch", np.zeros((0, self.dim))), dtype=float)
        if pending.ndim != 2 or pending.shape[1] != self.dim:
            raise AgentConfigError(f"voda state: novel_batch has shape {pending.shape}, expected (m, {self.dim})")
        self._novel_batch = pending.copy()
        if self._ground is not None:
            self._ground.set_state(state, "voda")
