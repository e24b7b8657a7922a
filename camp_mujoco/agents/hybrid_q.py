"""Hybrid Q-learning over a vector quantizer (thesis Alg. 1, two-timescale SA, eq. 2.6).

The fast component is tabular Q-learning on codevector indices; the slow one moves the
codevectors. Rewards are maximised (Gymnasium convention; the thesis writes costs and min).

Per transition (``observe``):

1. k = assign(phi(obs)), k' = assign(phi(next_obs)); phi standardises with Welford's running
   mean / variance when ``normalize`` (Alg. 4-5; the statistics take in every ``obs``), and
   scales the observation box to a cube of the same volume when ``box_scale`` (below).
2. ``Q[k, a] += alpha (r + gamma (1 - terminated) max_a' Q[k', a'] - Q[k, a])``;
   ``visit_counts[k, a] += 1``. Truncated episodes bootstrap (pass ``terminated=False``).
3. With ``replay_batch > 0`` the transition is stored and ``replay_batch`` stored transitions,
   drawn uniformly, get the same update with indices recomputed by the current quantizer.
4. Every ``vq_every`` transitions the quantizer is updated (slow timescale) with phi(obs), or
   with ``vq_replay_batch`` stored states when that is > 0; the split / merge / prune events
   it returns are applied to ``q_table`` and ``visit_counts`` (rules in ``quantizers.base``).
   With ``vq_priority = p > 0`` those states are drawn with probability proportional to
   (|TD error at storage| + 1e-3)^p instead of uniformly (a prioritised quantizer feed: the
   weighted distortion concentrates where value learning is hard).
5. A value-aware quantizer (``voda``) is told every online transition's TD error
   (``observe_td``): that is what its split test and its annealing pace read.

Held actions (``hold_action``; SMDP Q-learning over the aggregate, Sutton, Precup & Singh
1999): an action chosen in cell k is an option "repeat a until the state leaves cell k"
(at most ``hold_max`` decisions). The agent keeps returning it from ``act`` while the state
stays in k, sums the discounted rewards, and makes one update when the cell changes or the
episode terminates: ``Q[k, a] += alpha (R + gamma^tau max_a' Q[k', a'] - Q[k, a])`` with
R = sum_t gamma^t r_t over the tau decisions. This removes the self-transitions
Q[k, a] <- r + gamma max Q[k, .] that make an aggregated greedy policy dither inside large
cells, and exploration picks one random option per cell entry instead of one random heading
per decision. The greedy policy is the same either way (one action per cell). An option
pending when the episode ends (truncation) or when the codebook merges or prunes is
dropped without an update.

n-step targets (``n_step = n >= 2``): the update of step t waits until n transitions of
the episode have followed it, then
``Q[k_t, a_t] += alpha (sum_{i<m} gamma^i r_{t+i} + gamma^m max_a' Q[k_{t+m}, a'] - Q[k_t, a_t])``
with m = n. With ``n_step_cut`` (the default; Watkins's Q(lambda) cut, Sutton & Barto
2018, section 12.10) the return stops at the first later action that was not greedy when
it was taken (``Q[k, a] < max Q[k, .]`` then, over the allowed headings): m is its step, so
a target carries only the rewards of the greedy policy it estimates. Without the cut
(Rainbow's uncorrected multi-step returns) an exploring step's rewards, collisions
included, enter the targets of the n states before it. At a termination the pending
transitions get their exact discounted returns (up to a cut); at ``end_episode`` (a
truncation) they bootstrap on the last next state. Indices are computed at update time
(the codebook may have changed since the transition), and a value-aware quantizer is told
the TD error of each update at the state it updates. Why: under state aggregation a
one-step target bootstraps on the average value of the next cell, and a greedy cycle
between two cells whose actions point at each other is a fixed point of those averages;
an n-step target carries the rewards the policy actually collected. Not in any shipped
config: on the tuning seeds (``benchmarks/results/grid_vs_oda_2000ep/tuning.md``) the
uncut returns made voda's Q rows pessimistic (every route near a rack looked worse than
wandering, and training episodes ran to the decision limit), and with the cut voda still
trails one-step targets (thesis seeds 1000 / 1001 and dense_aisles 1000 at n = 5: success
0.9 / 0.1 / 0.0 against 1.0 / 0.9 / 1.0).

Action masks (``use_action_mask``; e.g. CampNav's ``info["action_mask"]`` from local
sensing): ``act``, ``greedy_action`` take ``mask`` (n,) of the current state and ``observe``
takes ``next_mask`` of the next one; the agent then explores, acts greedily and bootstraps
(max over a') over the allowed actions only. An all-zero mask means "no information" and
allows every action. Masks change nothing else: the Q-table keeps a row entry per action.

Loop splits (``loop_split``; needs a quantizer with ``split_at``, i.e. ``voda``): the agent
keeps the states of the current episode since its last exploring decision. When the state
after a greedy decision is within ``loop_tol`` (feature units; the Euclidean distance) of
the one p decisions earlier, 2 <= p <= ``loop_window``, for ``loop_patience`` consecutive
greedy decisions (the same p), the greedy policy is stuck in a cycle that learning has not
broken; the p states of the cycle go to ``quantizer.split_at``, which gives each its own
codevector (a ``Split`` child: a copy of its cell's Q row), and the history restarts. See the
quantizer's docstring for why this breaks the cycle. ``loop_detect = "dwell"`` replaces the
return test by a dwell test: the last ``loop_patience`` states after consecutive greedy
decisions all lie within ``loop_tol`` of their mean (the policy made no progress; a
decision moves the robot one step, so only a cycle or a stall stays in a small ball), and
those states go to ``split_at``. It also catches cycles that do not repeat exactly (the
greedy policy of a coarse cell wandering among three cells in front of a rack gap:
tuning.md, session 14), which no return distance of the period closes. With
``loop_start = E`` no cycle of the first E episodes counts: the greedy policy of early
training dwells everywhere, and splits made then take the room of novelty growth, which
stops at ``K_max - loop_reserve`` codevectors in all. Measured on the tuning seeds
(``benchmarks/results/grid_vs_oda_2000ep/tuning.md``, candidates 25 and 26): dwell splits
lose more starts than they save, from the start and from episode 1000 alike; not in any
shipped config. On the batched path each robot keeps its own history (``learn_batch(..., robot=rows)``, dropped by ``end_episode(robot=i)``).

Conflict splits (``conflict_split``; needs ``split_at``, i.e. ``voda``): on a frozen codebook
the agent counts, per (cell j, action a, other cell k), the one-step transitions from j
under a that land in k, and sums the states they left from. Every ``conflict_every``
episodes from episode ``conflict_start`` on, a pair of cells whose greedy actions lead into
each other (k is the most frequent other cell reached from j under j's greedy action, and
j from k under k's, each at least ``conflict_min`` times) is a greedy conflict: a robot
that crosses their boundary can be sent back and forth. Each side's mean crossing state
goes to ``quantizer.split_at`` (a ``Split`` child: a copy of its cell's Q row), within the
quantizer's loop reserve. Unlike loop splits this needs no cycle to have been run: the
conflict is read off the crossings, which exploration does not hide. The counts restart
whenever the codebook changes. Per sample only.

Box-scaled features (``box_scale``): the quantizer sees each state coordinate x_i times
s_i = g / extent_i, extent the observation box's side lengths and g their geometric mean, so
the box becomes a cube of the same volume and the quantizer's temperatures and radii keep
their units (m^2 and m on CampNav's (x, y)). A Euclidean cell that is round in that space
is as elongated in state space as the box, the way an n x n grid's cells are; the distance
is a diagonal Mahalanobis one, still a Bregman divergence. On a box with equal sides s = 1
and nothing changes, bit for bit. The quantizer's own parameters are read in feature units
(a grid's ``low`` / ``high`` included); figures read `state_codevectors` and `cells_of`.
Why: on a corridor the value changes slowly along it and fast across it.

Planning on the aggregate (``plan_every = E >= 1``; Dyna, Sutton 1990, as certainty-
equivalent value iteration on the aggregated MDP): at the end of every E-th episode the
replay buffer's transitions (``replay_capacity`` > 0) are assigned with the current
codebook, so the model always matches the cells, whatever splits or growth did since.
For each (cell k, action a) with data: the mean reward rbar[k, a], and the share of its
transitions that did not terminate and went on to cell k'. Then ``plan_sweeps`` sweeps of
``Q[k, a] = rbar[k, a] + gamma sum_k' P[k, a, k'] max_a' Q[k', a']`` set Q of every such
pair (with ``plan_step`` = s < 1: move it a fraction s of the way there; with
``plan_start = "goal"`` plans begin at the end of the first episode that ends with a
positive terminal reward). Pairs without
data keep their Q and are read as the bootstrap. Q-learning goes on online between plans.
Why: with alpha at its floor, one-step Q-learning carries the goal's value back one cell
per visit, so a region that routes rarely cross keeps flat rows, and its greedy policy
cycles. Value iteration on the stored transitions carries the value along every route in
the buffer. Per sample only. Not in any shipped config: on the tuning seeds the greedy
policy flips between plans, full steps or tenth steps alike, because value iteration on an
aggregated model uses routes that the mixing of states within a cell allows and no single
state can follow (``benchmarks/results/grid_vs_oda_2000ep/tuning.md``, candidates 37-38).

Greedy probes (``greedy_every = g >= 2``): every g-th training episode (episode index e with
e % g == g - 1) runs at epsilon 0: the agent acts greedily from a training start and learns
as always. A greedy cycle that exploration would break at random (and the loop detector
would then rarely see ``loop_patience`` closures in a row) persists in a probe, so with
``loop_split`` the cycles of the current greedy policy from the training start distribution
get split during training. The probes are training episodes: they count against the budget,
and they never use evaluation starts.

Exploration: with probability epsilon a uniform action; otherwise the greedy action, plus,
when ``explore_bonus = c > 0`` and exploring, a count bonus: argmax_a Q[k, a] + c /
sqrt(1 + visit_counts[k, a]) (optimism for rarely tried actions of a cell; greedy
evaluation never adds it).

Novelty values (``novelty_bonus = b > 0``; MBIE-EB's count bonus, Strehl & Littman 2008,
learnt as a separate value, as RND's intrinsic head, Burda et al. 2019): a second table U
(K, n) learns the discounted sum of count bonuses along the behaviour,
``U[k, a] += alpha (b / sqrt(1 + n[k, a]) + g (1 - terminated) max_a' U[k', a'] - U[k, a])``
(n: the pair's visits before this one; g = ``novelty_gamma``, default the agent's gamma),
from ``U = b / (1 - g)`` for every untried pair and every row that novelty growth adds.
A shorter novelty horizon (g < gamma) makes U local: a region whose pairs have all been
tried stops looking novel although an untried pair is still reachable a long way off.
Exploring greedy choices take ``argmax_a Q[k, a] + U[k, a]``; greedy evaluation reads Q
alone, which learns off-policy from the same transitions as always. Why: a count bonus added when acting (``explore_bonus``)
is myopic: it only favours the untried actions of the current cell. A route that first
leads away from the goal (out of a room whose door faces away, around the end of a wall)
pays a handover and negative progress before anything is gained, so with Q alone the
cycle in front of the obstacle looks better than the first steps of the detour. U carries
"how much untried territory lies down this action" back through the cells that lead
there, and fades where everything is tried (the bonus falls as 1 / sqrt(n)). One-step,
per-sample updates only (no held actions, n-step targets, replayed updates, soft
aggregation or ``explore_bonus``).

Averaged values for the greedy policy (``q_average = H >= 1`` episodes; iterate averaging,
Ruppert 1988, Polyak & Juditsky 1992): at every episode end a second table
``Qbar[k] += (Q[k] - Qbar[k]) / min(age_k, H)`` for every row k, with age_k the episode
ends since the row's cell last changed: the plain mean of the row's episode-end values up
to age H, then an exponential average with time constant H episodes. A row whose cell a
split, merge or novelty growth creates or changes starts again from its age 0 (its
Qbar is then Q at the next episode end), so a row that appears late is not read through
an average of values it never had. ``greedy_action`` / ``greedy_actions`` (evaluation,
figures, videos) read Qbar; learning and the exploring agent's greedy choices read Q, so
training is the same number for number with or without it. Why: with a constant step
floor (``alpha_min``) Q keeps moving by alpha times the TD noise, and under state
aggregation the argmax of two near-equal actions of a cell can flip from one episode to
the next; a greedy policy read off the last table is then a draw from that fluctuation,
and one flipped cell on a route can turn it into a cycle (a lost start). The average over
the last H episodes has the same mean and a fraction of the fluctuation. Measured
(``benchmarks/results/grid_vs_oda_2000ep/tuning.md``, session 12): alone it changes
nothing on voda at K_max = 121, whose last tables are already stable; with replayed
updates (``replay_batch``), whose last tables are not, it is what keeps the good policy.
Per sample, hard aggregation only (no soft aggregation).

A frozen target table (``target_every = M >= 1`` episodes; DQN's target network, Mnih et
al. 2015, for a table): the one-step, held-action and n-step targets bootstrap on
``max_a Qt[k', a]`` instead of Q, where ``Qt`` is a copy of Q taken every M episode ends
(and at the start). Qt follows the rows through splits, merges and novelty growth as Q
does (a new row starts at ``q_init`` in both until the next copy). Why: with replayed
updates a change of one row moves the targets of every row that bootstraps on it within
the same episode, a feedback loop that can drive a learnt route out of the table
(``benchmarks/results/grid_vs_oda_2000ep/tuning.md``, sessions 12-13); with frozen
targets the rows move towards values that stay put for M episodes. The greedy policy
and exploration read Q (or Qbar) as before. Per sample, hard aggregation only.
``target_start = "goal"`` bootstraps on Q itself until the first terminal transition with
a positive reward (in the CAMP reward only the goal's); the copy is taken at the end of
that episode and refreshed every M episode ends from then on. The hypothesis it tests:
before the first arrival there is no goal value to protect, and frozen targets only slow
the spread of the step penalties that push exploration away from visited cells. Measured
(tuning.md, candidate 24): it does not help, because the first arrival comes early; with
replay and M = 20 dead_zone's greedy policy reaches the goal at no evaluation either way.

Schedules, e = number of finished episodes (``end_episode``):

    epsilon_e = max(epsilon_min, epsilon * epsilon_decay ** e)   (0 in a greedy probe)
    alpha_e   = max(alpha_min,   alpha   * alpha_decay   ** e)
    beta_e    = vq_step * vq_step_decay ** e      (SVQ / SOM step size; ODA has its own)

Two timescales need beta/alpha -> 0: for quantizers that take the agent's step size (SVQ,
SOM) the constructor requires ``vq_step_decay < 1`` and either ``vq_step_decay < alpha_decay``
or ``alpha_min > 0``. ODA's step size 1/(1 + bb_init + n bb_step) decays within each level and
the codebook freezes when annealing ends, after which beta = 0.

Visit-count step sizes (``alpha_count = True``): the update of Q[k, a] steps by
``max(alpha_e, 1 / (1 + visit_counts[k, a]))``, so a pair's first update replaces its
initial value, its n-th moves it by 1 / n (the running mean of its targets) until the
episode schedule takes over. A row that appears late (novelty growth, a split's copy keeps
its parent's counts) is learnt as fast as the early ones instead of at the decayed
alpha_e, which is what lets optimistic initial values (``q_init``) wash out after a few
tries wherever they are first tried (Even-Dar & Mansour 2003 for such step sizes).

Soft state aggregation (``soft_temperature = T > 0``, feature units squared; Singh,
Jaakkola & Jordan 1995): a state belongs to every codevector with ODA's Gibbs weights
``w_j(x) ~ exp(-||x - mu_j||^2 / T)`` (normalised to sum 1), its values are the blend
``Q(x, a) = sum_j w_j(x) Q[j, a]`` (acting, greedy policy and bootstrap alike), and an
update moves every row toward the target in proportion to its weight,
``Q[j, a] += alpha w_j(x) (y - Q[j, a])`` with ``y = r + gamma max_a' Q(x', a')``: each
row is a weighted average of its members' targets (an averager, so the iteration stays a
contraction). As T -> 0 it is the hard rule above. Near a Voronoi boundary both rows learn
from and act on the same states, which removes the two-cell greedy cycles of the hard
partition when the values themselves agree there. Visit counts, the TD errors told to a
value-aware quantizer and loop/conflict bookkeeping stay on the nearest codevector.
"""

from __future__ import annotations

import os
from collections import deque
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix

from .checkpoint import (check_agent_arrays, json_array, load_npz, read_json, rng_from_json,
                         rng_to_json, save_npz)
from .errors import (
    AgentConfigError,
    CheckpointError,
    ObservationError,
    check_bool,
    check_in_unit_interval,
    check_int,
    check_nonnegative,
)
from .divergences import SquaredEuclidean
from .normalization import WelfordNormalizer
from .quantizers import Grow, Merge, Prune, Quantizer, Split, apply_events, make_quantizer
from .replay import ReplayBuffer

__all__ = ["HybridQAgent", "gibbs_weights"]

_FORMAT = "camp_mujoco.agents.HybridQAgent/1"
TARGET_STARTS = ("start", "goal")  # when a target table (``target_start``) or planning (``plan_start``) starts
LOOP_DETECTS = ("return", "dwell")  # what closes a greedy cycle (``loop_detect``)


class _LoopHistory:
    """One episode's loop-detection state: the features since its last exploring decision
    (at most ``loop_window + 1``; ``loop_patience`` with the dwell test) and (period,
    consecutive decisions that closed a cycle of it)."""

    __slots__ = ("states", "run")

    def __init__(self):
        self.states: list[np.ndarray] = []
        self.run = (0, 0)


def _loops_from_arrays(arrays: dict, dim: int, path) -> dict[int, _LoopHistory]:
    """The batched path's per-robot loop histories of a checkpoint (``save``)."""
    robots, lengths = arrays["loops/robots"], arrays["loops/lengths"]
    runs, states = arrays["loops/runs"], arrays["loops/states"]
    if robots.ndim != 1 or lengths.shape != robots.shape or runs.shape != (robots.size, 2) \
            or (lengths < 0).any() or states.shape != (int(lengths.sum()), dim):
        raise CheckpointError(f"{path}: inconsistent loop histories (robots {robots.shape}, "
                              f"lengths {lengths.shape}, runs {runs.shape}, states {states.shape})")
    loops, offset = {}, 0
    for r, n, run in zip(robots.tolist(), lengths.tolist(), runs.tolist()):
        loop = loops[int(r)] = _LoopHistory()
        loop.states = [np.array(f, dtype=float) for f in states[offset:offset + n]]
        loop.run = (int(run[0]), int(run[1]))
        offset += n
    return loops


def _crossings_from_arrays(arrays: dict, shape: tuple, path) -> tuple[np.ndarray, np.ndarray]:
    """Conflict splits' crossing counts (K, n, K) and state sums (K, n, K, d) of a
    checkpoint (``save``); ``shape`` is (K, n, K, d)."""
    counts = np.asarray(arrays["conflicts/counts"], dtype=float).copy()
    sums = np.asarray(arrays["conflicts/sums"], dtype=float).copy()
    if counts.shape != shape[:3] or sums.shape != shape or (counts < 0).any():
        raise CheckpointError(f"{path}: inconsistent conflict counts {counts.shape} / sums "
                              f"{sums.shape} for (K, actions, K, d) = {shape}")
    return counts, sums


def _ages_after(age: np.ndarray, events) -> np.ndarray:
    """Row ages (K',) after ``events`` (rules of ``apply_events``): a row that an event
    creates (split child, growth) or whose cell it changes (split parent, merge survivor)
    has age 0; the others keep theirs."""
    age = np.array(age, dtype=float)
    for ev in events:
        if isinstance(ev, Split):
            age[ev.parent] = 0.0
            age = np.append(age, 0.0)
        elif isinstance(ev, Grow):
            age = np.append(age, 0.0)
        elif isinstance(ev, Merge):
            age[ev.keep] = 0.0
            age = np.delete(age, ev.removed)
        elif isinstance(ev, Prune):
            age = np.delete(age, ev.removed)
    return age


def _row_max(row: np.ndarray, allowed: np.ndarray | None) -> float:
    """max over the allowed actions (all when ``allowed`` is None) of one row of values."""
    return float(row.max() if allowed is None else row[allowed].max())


def gibbs_weights(x: np.ndarray, codevectors: np.ndarray, temperature: float) -> np.ndarray:
    """ODA's association of states with codevectors: ``w_j(x) ~ exp(-||x - mu_j||^2 / T)``,
    normalised to sum 1 over j. ``x`` (d,) or (m, d) features, ``codevectors`` (K, d),
    ``temperature`` T > 0 [feature units^2]; returns (K,) or (m, K). Shifted by each
    state's nearest distance, so no weight underflows to an all-zero row."""
    d2 = ((np.asarray(x, dtype=float)[..., None, :] - codevectors) ** 2).sum(axis=-1)
    w = np.exp(-(d2 - d2.min(axis=-1, keepdims=True)) / temperature)
    return w / w.sum(axis=-1, keepdims=True)


class HybridQAgent:
    """Tabular Q-learning on the indices of an online quantizer.

    Parameters
    ----------
    observation_space : gymnasium.spaces.Box
        Flat Box of dimension d; must equal the quantizer's ``dim``.
    action_space : gymnasium.spaces.Discrete
        n actions (``start`` offset honoured).
    quantizer : Quantizer
        Any quantizer from ``make_quantizer``; the agent reseeds it from ``seed``.
    gamma : float in [0, 1]         discount (default 0.99)
    alpha, alpha_decay, alpha_min   Q learning rate and its per-episode decay (0.5, 0.999, 0.0)
    alpha_count : bool              step at least 1 / (1 + visits of the pair) (module docstring)
    soft_temperature : float >= 0   soft state aggregation at this temperature (0: hard)
    epsilon, epsilon_decay, epsilon_min   exploration (1.0, 0.995, 0.01)
    vq_every : int >= 0             quantizer update every n transitions; 0 disables
    vq_step, vq_step_decay          SVQ / SOM step size beta and its per-episode decay
    normalize : bool                Welford standardisation before quantizing
    box_scale : bool                quantize states scaled to a cube of the box's volume
                                    (module docstring)
    replay_capacity : int >= 0      replay buffer size (0: no buffer)
    replay_batch : int >= 0         replayed Q updates per transition
    vq_replay_batch : int >= 0      states drawn from the buffer per quantizer update
    q_init : float                  initial Q value of every (row, action)
    vq_priority : float >= 0        exponent of the prioritised quantizer feed (0: uniform)
    explore_bonus : float >= 0      count bonus c of exploring greedy actions (0: none)
    novelty_bonus : float >= 0      count bonus b of the novelty values U (0: none)
    novelty_gamma : float in [0, 1) or None   discount g of U (None: gamma)
    hold_action : bool              hold each action until the cell changes (SMDP updates)
    hold_max : int >= 1             longest hold [decisions]
    use_action_mask : bool          the training loop passes the env's action masks
    loop_split : bool               split the cells of greedy cycles (module docstring)
    loop_window : int >= 2          longest cycle detected [decisions]
    loop_tol : float >= 0           return distance that closes a cycle [feature units]
    loop_patience : int >= 1        consecutive greedy decisions that close a cycle before
                                    its cells split (a persistent cycle, not a transient)
    loop_start : int >= 0           first episode index whose greedy cycles may split
    loop_detect : "return" | "dwell"   what closes a cycle: a return within loop_tol of the
                                    state p decisions earlier, or loop_patience states within
                                    loop_tol of their mean (module docstring)
    greedy_every : int, 0 or >= 2   every n-th training episode a greedy probe (0: none)
    n_step : int >= 1               length of the Q targets [transitions] (1: one-step)
    n_step_cut : bool               cut n-step returns at non-greedy actions (Watkins)
    conflict_split : bool           split the crossing regions of greedy conflicts
    conflict_every : int >= 1       episodes between conflict checks
    conflict_min : int >= 1         crossings each way before a pair counts as a conflict
    conflict_start : int >= 0       first episode index of a conflict check
    q_average : int >= 0            greedy policy on Q averaged over episodes, horizon H [episodes]
                                    (0: the current Q; module docstring)
    target_every : int >= 0         bootstrap on a copy of Q refreshed every M episodes
                                    [episodes] (0: on Q itself; module docstring)
    target_start : "start" | "goal" when the copy starts: at once, or at the end of the
                                    first episode with a positive terminal reward
    plan_every : int >= 0           value iteration on the aggregate model of the replay
                                    buffer every n episodes (0: never; module docstring)
    plan_sweeps : int >= 1          sweeps of each plan
    plan_step : float in (0, 1]     fraction of the way each plan moves Q to its result
    plan_start : "start" | "goal"   plans from the first episode, or from the end of the first
                                    episode with a positive terminal reward
    seed : int                      one seed for the agent and its quantizer
    """

    def __init__(self, observation_space, action_space, quantizer: Quantizer, *, gamma=0.99,
                 alpha=0.5, alpha_decay=0.999, alpha_min=0.0, epsilon=1.0, epsilon_decay=0.995,
                 epsilon_min=0.01, vq_every=1, vq_step=0.05, vq_step_decay=0.99, normalize=False,
                 box_scale=False, replay_capacity=0, replay_batch=0, vq_replay_batch=0, q_init=0.0,
                 vq_priority=0.0, explore_bonus=0.0, hold_action=False, hold_max=50,
                 use_action_mask=False, loop_split=False, loop_window=4, loop_tol=0.25,
                 loop_patience=10, loop_start=0, loop_detect="return", greedy_every=0,
                 n_step=1, n_step_cut=True,
                 conflict_split=False, conflict_every=10, conflict_min=20, conflict_start=0,
                 alpha_count=False, soft_temperature=0.0, novelty_bonus=0.0, novelty_gamma=None,
                 q_average=0, target_every=0, target_start="start", plan_every=0,
                 plan_sweeps=200, plan_step=1.0, plan_start="start", seed=0):
        from gymnasium import spaces  # here, so that importing the agents needs no gymnasium

        if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
            raise AgentConfigError(f"observation_space must be a 1-D gymnasium Box, got {observation_space!r}")
        if not isinstance(action_space, spaces.Discrete):
            raise AgentConfigError(f"action_space must be gymnasium Discrete, got {action_space!r}")
        if not isinstance(quantizer, Quantizer):
            raise AgentConfigError(f"quantizer must be a Quantizer (see make_quantizer), got {quantizer!r}")
        self.observation_space = observation_space
        self.action_space = action_space
        self.obs_dim = int(observation_space.shape[0])
        self.n_actions = int(action_space.n)
        self.action_start = int(action_space.start)
        if quantizer.dim != self.obs_dim:
            raise AgentConfigError(f"quantizer dim {quantizer.dim} != observation dimension {self.obs_dim}")
        self.quantizer = quantizer
        self.gamma = check_in_unit_interval("gamma", gamma, allow_zero=True)
        self.alpha0 = check_in_unit_interval("alpha", alpha)
        self.alpha_decay = check_in_unit_interval("alpha_decay", alpha_decay)
        self.alpha_min = check_in_unit_interval("alpha_min", alpha_min, allow_zero=True)
        self.alpha_count = check_bool("alpha_count", alpha_count)
        self.soft_temperature = check_nonnegative("soft_temperature", soft_temperature)
        self.epsilon0 = check_in_unit_interval("epsilon", epsilon, allow_zero=True)
        self.epsilon_decay = check_in_unit_interval("epsilon_decay", epsilon_decay)
        self.epsilon_min = check_in_unit_interval("epsilon_min", epsilon_min, allow_zero=True)
        self.vq_every = check_int("vq_every", vq_every, minimum=0)
        self.vq_step0 = check_in_unit_interval("vq_step", vq_step)
        self.vq_step_decay = check_in_unit_interval("vq_step_decay", vq_step_decay)
        if quantizer.name in ("svq", "som") and self.vq_every > 0:
            slow = self.vq_step_decay < 1.0 and (self.vq_step_decay < self.alpha_decay or self.alpha_min > 0)
            if not slow:
                raise AgentConfigError(
                    "two-timescale condition beta/alpha -> 0 fails: need vq_step_decay < 1 and "
                    f"(vq_step_decay < alpha_decay or alpha_min > 0), got vq_step_decay={vq_step_decay!r}, "
                    f"alpha_decay={alpha_decay!r}, alpha_min={alpha_min!r}"
                )
        self.normalize = bool(normalize)
        self.box_scale = bool(box_scale)
        if self.box_scale and self.normalize:
            raise AgentConfigError("box_scale and normalize are two feature maps; choose one")
        self._scale = self._box_scale(observation_space) if self.box_scale else None
        self.replay_capacity = check_int("replay_capacity", replay_capacity, minimum=0)
        self.replay_batch = check_int("replay_batch", replay_batch, minimum=0)
        self.vq_replay_batch = check_int("vq_replay_batch", vq_replay_batch, minimum=0)
        if (self.replay_batch or self.vq_replay_batch) and self.replay_capacity == 0:
            raise AgentConfigError("replay_batch / vq_replay_batch > 0 need replay_capacity > 0")
        if not np.isfinite(q_init):
            raise AgentConfigError(f"q_init must be finite, got {q_init!r}")
        self.q_init = float(q_init)
        self.vq_priority = check_nonnegative("vq_priority", vq_priority)
        if self.vq_priority > 0 and not self.vq_replay_batch:
            raise AgentConfigError("vq_priority > 0 needs vq_replay_batch > 0 (it weights the replayed feed)")
        self.explore_bonus = check_nonnegative("explore_bonus", explore_bonus)
        self.hold_action = check_bool("hold_action", hold_action)
        self.hold_max = check_int("hold_max", hold_max, minimum=1)
        self.use_action_mask = check_bool("use_action_mask", use_action_mask)
        if self.hold_action and self.replay_batch:
            raise AgentConfigError("hold_action does not combine with replay_batch > 0 (replayed "
                                   "single-decision updates would reintroduce self-transitions)")
        self.loop_split = check_bool("loop_split", loop_split)
        self.loop_window = check_int("loop_window", loop_window, minimum=2)
        self.loop_tol = check_nonnegative("loop_tol", loop_tol)
        self.loop_patience = check_int("loop_patience", loop_patience, minimum=1)
        self.loop_start = check_int("loop_start", loop_start, minimum=0)
        if loop_detect not in LOOP_DETECTS:
            raise AgentConfigError(f"loop_detect must be one of {LOOP_DETECTS}, got {loop_detect!r}")
        self.loop_detect = loop_detect
        if self.loop_split and not hasattr(quantizer, "split_at"):
            raise AgentConfigError(f"loop_split needs a quantizer that can split at given states "
                                   f"(voda), got {quantizer.name!r}")
        self.greedy_every = check_int("greedy_every", greedy_every, minimum=0)
        if self.greedy_every == 1:
            raise AgentConfigError("greedy_every must be 0 (no greedy probes) or >= 2 (every "
                                   "n-th episode greedy), got 1: no episode would explore")
        self.n_step = check_int("n_step", n_step, minimum=1)
        if self.n_step > 1 and (self.hold_action or self.replay_batch):
            raise AgentConfigError(f"n_step = {self.n_step} does not combine with hold_action or "
                                   "replay_batch > 0 (both make one-step updates of their own)")
        if not isinstance(n_step_cut, (bool, np.bool_)):
            raise AgentConfigError(f"n_step_cut must be a bool, got {n_step_cut!r}")
        self.n_step_cut = bool(n_step_cut)
        self.conflict_split = check_bool("conflict_split", conflict_split)
        self.conflict_every = check_int("conflict_every", conflict_every, minimum=1)
        self.conflict_min = check_int("conflict_min", conflict_min, minimum=1)
        self.conflict_start = check_int("conflict_start", conflict_start, minimum=0)
        if self.conflict_split and not hasattr(quantizer, "split_at"):
            raise AgentConfigError(f"conflict_split needs a quantizer that can split at given "
                                   f"states (voda), got {quantizer.name!r}")
        if self.conflict_split and (self.hold_action or self.n_step > 1):
            raise AgentConfigError("conflict_split counts one-step crossings; it does not "
                                   "combine with hold_action or n_step > 1")
        if self.soft_temperature > 0 and (self.hold_action or self.n_step > 1 or self.replay_batch
                                          or self.explore_bonus > 0):
            raise AgentConfigError("soft_temperature > 0 does not combine with hold_action, "
                                   "n_step > 1, replay_batch > 0 or explore_bonus > 0")
        self.plan_every = check_int("plan_every", plan_every, minimum=0)
        self.plan_sweeps = check_int("plan_sweeps", plan_sweeps, minimum=1)
        self.plan_step = check_in_unit_interval("plan_step", plan_step)
        if plan_start not in TARGET_STARTS:
            raise AgentConfigError(f"plan_start must be one of {TARGET_STARTS}, got {plan_start!r}")
        self.plan_start = plan_start
        self.plan_live = plan_start == "start"  # plans run (with plan_every)
        if self.plan_every and not replay_capacity:
            raise AgentConfigError("plan_every > 0 builds its model from the replay buffer; "
                                   "set replay_capacity > 0")
        self.novelty_bonus = check_nonnegative("novelty_bonus", novelty_bonus)
        if self.novelty_bonus > 0 and (self.hold_action or self.n_step > 1 or self.replay_batch
                                       or self.soft_temperature > 0 or self.explore_bonus > 0):
            raise AgentConfigError("novelty_bonus > 0 does not combine with hold_action, n_step > 1, "
                                   "replay_batch > 0, soft_temperature > 0 or explore_bonus > 0")
        self.novelty_gamma = (None if novelty_gamma is None else
                              check_in_unit_interval("novelty_gamma", novelty_gamma, allow_zero=True))
        if self.novelty_bonus > 0 and self._novelty_discount >= 1.0:
            raise AgentConfigError("novelty_bonus > 0 needs a novelty discount < 1 (untried pairs "
                                   "start at novelty_bonus / (1 - novelty_gamma)); got "
                                   f"gamma={self.gamma!r}, novelty_gamma={novelty_gamma!r}")
        self.q_average = check_int("q_average", q_average, minimum=0)
        if self.q_average and self.soft_temperature > 0:
            raise AgentConfigError("q_average > 0 does not combine with soft_temperature > 0 "
                                   "(the averaged table is read with hard aggregation)")
        self.target_every = check_int("target_every", target_every, minimum=0)
        if self.target_every and self.soft_temperature > 0:
            raise AgentConfigError("target_every > 0 does not combine with soft_temperature > 0 "
                                   "(the soft update bootstraps on the blended Q)")
        if target_start not in TARGET_STARTS:
            raise AgentConfigError(f"target_start must be one of {TARGET_STARTS}, got {target_start!r}")
        self.target_start = target_start
        self.seed = check_int("seed", seed, minimum=0)

        agent_ss, quant_ss = np.random.SeedSequence(self.seed).spawn(2)
        self.rng = np.random.default_rng(agent_ss)
        self.quantizer.set_rng(np.random.default_rng(quant_ss))
        self.normalizer = WelfordNormalizer(self.obs_dim) if self.normalize else None
        self.replay = ReplayBuffer(self.replay_capacity, self.obs_dim) if self.replay_capacity else None
        self._value_aware = hasattr(quantizer, "observe_td")
        if self._value_aware:
            box_low, box_high = observation_space.low, observation_space.high
            if self.normalize:  # the feature box of standardised states is not known
                box_low = box_high = None
            elif self._scale is not None:
                box_low, box_high = box_low * self._scale, box_high * self._scale
            quantizer.bind(self.n_actions, box_low, box_high)
        self.q_table = np.full((quantizer.K, self.n_actions), self.q_init)
        self.visit_counts = np.zeros((quantizer.K, self.n_actions))
        self.novelty_table = np.full((quantizer.K, self.n_actions), self._novelty_init)
        self.q_average_table = self.q_table.copy()  # Qbar; follows the rows even when off
        self.q_average_age = np.zeros(quantizer.K)  # episode ends since each row's cell changed
        self.target_table = self.q_table.copy()  # Qt; follows the rows even when off
        self.target_live = target_start == "start"  # bootstrap on Qt (with target_every)
        self._goal_seen = False  # a positive terminal reward in the current episode
        self.epsilon = self.epsilon0
        self.alpha = self.alpha0
        self.vq_step = self.vq_step0
        self.episodes = 0
        self.steps = 0
        self._version = 0  # bumped whenever the state -> index map may have changed
        self._option: list | None = None  # pending held action: [k, a, R, gamma^tau, tau, x0]
        self._greedy_choice = False  # whether the last act() chose the greedy action
        self._loop = _LoopHistory()  # the per-sample episode's loop history
        self._robot_loops: dict[int, _LoopHistory] = {}  # the batched path's, per robot
        self._greedy_rows = np.zeros(0, dtype=bool)  # which robots the last act_batch had greedy
        self._crossings: tuple[np.ndarray, np.ndarray] | None = None  # conflict splits' counts
        self._pending: deque = deque()  # n-step: (x, a, r, greedy, next mask), oldest first
        self._pending_boot = None  # n-step: (next state, its allowed mask) of the newest
        self._cache_version, self._cache_key, self._cache_k = -1, b"", 0
        self._soft_cache: tuple = (-1, b"", None)  # (version, state bytes, weights (K,))
        self._batch_cache: tuple | None = None  # (version, states, indices) of the batched path
        self._schedule_table = np.zeros((2, 0))  # (epsilon, alpha) per episode index, see schedules

    # ------------------------------------------------------------------ internals
    @property
    def _novelty_discount(self) -> float:
        return self.gamma if self.novelty_gamma is None else self.novelty_gamma

    @property
    def _novelty_init(self) -> float:
        """U of an untried pair: the largest discounted bonus sum, b / (1 - g) (0 off)."""
        return self.novelty_bonus / (1.0 - self._novelty_discount) if self.novelty_bonus > 0 else 0.0

    def _check_obs(self, obs, what="obs") -> np.ndarray:
        x = np.asarray(obs, dtype=float)
        if x.shape != (self.obs_dim,):
            raise ObservationError(f"{what} must have shape ({self.obs_dim},), got {x.shape}")
        if not np.isfinite(x.sum()):  # one reduction; NaN or inf anywhere makes the sum non-finite
            raise ObservationError(f"{what} contains NaN or inf: {x.tolist()}")
        return x

    @staticmethod
    def _box_scale(observation_space) -> np.ndarray | None:
        """s (d,) with s_i = g / extent_i, g the geometric mean of the box's extents (the
        scaled box is a cube of the box's volume); None when every extent is equal (s = 1:
        the features are the states, bit for bit)."""
        extent = np.asarray(observation_space.high, float) - np.asarray(observation_space.low, float)
        if not (np.isfinite(extent).all() and (extent > 0).all()):
            raise AgentConfigError(f"box_scale needs a finite observation box with positive "
                                   f"extents, got low {observation_space.low.tolist()}, high "
                                   f"{observation_space.high.tolist()}")
        if (extent == extent[0]).all():
            return None
        return np.exp(np.log(extent).mean()) / extent

    def _features(self, x: np.ndarray) -> np.ndarray:
        if self.normalizer is not None:
            return self.normalizer.transform(x)
        return x * self._scale if self._scale is not None else x

    def cells_of(self, states) -> np.ndarray:
        """The cell (Q-table row) of each state (n, obs_dim), as the agent assigns it."""
        x = np.asarray(states, dtype=float).reshape(-1, self.obs_dim)
        return np.asarray(self.quantizer.assign(self._features(x)))  # checked: finite, (n, d)

    @property
    def state_codevectors(self) -> np.ndarray:
        """The codevectors (K, obs_dim) in state units (the quantizer's own are in feature
        units: standardised with ``normalize``, scaled with ``box_scale``)."""
        mu = np.asarray(self.quantizer.codevectors, dtype=float)
        if self.normalizer is not None:
            return self.normalizer.inverse_transform(mu)
        return mu / self._scale if self._scale is not None else mu.copy()

    def _index(self, x: np.ndarray) -> int:
        # One-entry cache: observe() computes the index of next_obs, which the next act()
        # needs again; any quantizer or normaliser update invalidates it.
        key = x.tobytes()
        if self._cache_version == self._version and self._cache_key == key:
            return self._cache_k
        k = self.quantizer._assign_one(self._features(x))
        self._cache_version, self._cache_key, self._cache_k = self._version, key, k
        return k

    def _indices(self, x: np.ndarray) -> np.ndarray:
        return self.quantizer._assign_many(self._features(x))

    def _allowed(self, mask) -> np.ndarray | None:
        """Boolean (n,) of the allowed actions, or None for "all" (no mask or all zero)."""
        if mask is None:
            return None
        m = np.asarray(mask)
        if m.shape != (self.n_actions,):
            raise ObservationError(f"action mask must have shape ({self.n_actions},), got {m.shape}")
        allowed = m.astype(bool)
        return allowed if allowed.any() else None

    def _best(self, k: int, allowed: np.ndarray | None) -> float:
        """The bootstrap value max_a of row k: of Qt with ``target_every``, else of Q."""
        frozen = self.target_every and self.target_live
        return _row_max((self.target_table if frozen else self.q_table)[k], allowed)

    def _step_size(self, k: int, a: int) -> float:
        """The step of an update of Q[k, a]: alpha_e, or 1 / (1 + visits) when larger with
        ``alpha_count`` (module docstring)."""
        if self.alpha_count:
            return max(self.alpha, 1.0 / (1.0 + self.visit_counts[k, a]))
        return self.alpha

    def _soft_weights(self, x: np.ndarray) -> np.ndarray:
        """Gibbs weights (K,) of raw state ``x`` over the codevectors (module docstring);
        the last state's are cached until the codebook or the normaliser changes."""
        key = x.tobytes()
        version, cached_key, w = self._soft_cache
        if version == self._version and cached_key == key:
            return w
        w = gibbs_weights(self._features(x), self.quantizer.codevectors, self.soft_temperature)
        self._soft_cache = (self._version, key, w)
        return w

    def _values(self, x: np.ndarray) -> np.ndarray:
        """Q(x, .) (n_actions,): the nearest codevector's row, or the soft blend."""
        if self.soft_temperature > 0:
            return self._soft_weights(x) @ self.q_table
        return self.q_table[self._index(x)]

    def _soft_td(self, x, k: int, a: int, r: float, x2, terminated: bool, allowed) -> float:
        """The soft update of every row's Q[., a] (module docstring); returns the TD error
        of the blended value, which the nearest codevector ``k`` is told."""
        if terminated:
            target = r
        else:
            target = r + self.gamma * _row_max(self._values(x2), allowed)
        w = self._soft_weights(x)
        column = self.q_table[:, a]
        td = target - float(w @ column)
        column += self._step_size(k, a) * w * (target - column)
        self.visit_counts[k, a] += 1.0
        if self._value_aware:
            self.quantizer.observe_td(self._features(x), k, a, td)
        return td

    def _move(self, k: int, a: int, target: float, x=None) -> float:
        """Move Q[k, a] towards ``target`` (step alpha, or 1 / (1 + visits) when larger
        with ``alpha_count``), count the visit and, with a value-aware quantizer and the
        updated state ``x``, tell it the TD error."""
        td = target - self.q_table[k, a]
        self.q_table[k, a] += self._step_size(k, a) * td
        self.visit_counts[k, a] += 1.0
        if x is not None and self._value_aware:
            self.quantizer.observe_td(self._features(x), k, a, float(td))
        return float(td)

    def _td(self, k: int, a: int, r: float, k2: int, terminated: bool, allowed=None,
            x=None) -> float:
        if self.novelty_bonus > 0:  # before _move counts the visit
            bonus = self.novelty_bonus / np.sqrt(1.0 + self.visit_counts[k, a])
            u_target = bonus if terminated else bonus + self._novelty_discount * _row_max(
                self.novelty_table[k2], allowed)
            self.novelty_table[k, a] += self._step_size(k, a) * (u_target - self.novelty_table[k, a])
        target = r if terminated else r + self.gamma * self._best(k2, allowed)
        return self._move(k, a, target, x)

    def _hold(self, x, k: int, a: int, r: float, k2: int, terminated: bool, allowed=None) -> float:
        """Accumulate a held action; one SMDP update when it ends (module docstring)."""
        opt = self._option
        if opt is None or opt[0] != k or opt[1] != a:
            opt = self._option = [k, a, 0.0, 1.0, 0, x]
        opt[2] += opt[3] * r
        opt[3] *= self.gamma
        opt[4] += 1
        if not (terminated or k2 != k or opt[4] >= self.hold_max):
            return 0.0
        self._option = None
        target = opt[2] if terminated else opt[2] + opt[3] * self._best(k2, allowed)
        return self._move(k, a, target, opt[5])

    def _n_step(self, x, a: int, r: float, x2, terminated: bool, allowed) -> float:
        """Queue a transition; update the oldest pending one when n have followed it, all
        of them at a termination (module docstring). Returns the last update's TD error."""
        own_mask = self._pending[-1][4] if self._pending else None
        row = self.q_table[self._index(x)]
        greedy = row[a] >= (row.max() if own_mask is None else row[own_mask].max())
        self._pending.append((x, a, r, bool(greedy), allowed))
        self._pending_boot = None if terminated else (x2, allowed)
        if terminated:
            return self._flush_pending()
        if len(self._pending) == self.n_step:
            return self._update_oldest()
        return 0.0

    def _update_oldest(self) -> float:
        """The n-step (or shorter, at an episode's end) update of the oldest pending
        transition, bootstrapping on ``_pending_boot`` unless the episode terminated."""
        ret, discount, boot = 0.0, 1.0, self._pending_boot
        for i, (x, _, r, greedy, _) in enumerate(self._pending):
            if i > 0 and self.n_step_cut and not greedy:  # Watkins: bootstrap before it
                boot = (x, self._pending[i - 1][4])
                break
            ret += discount * r
            discount *= self.gamma
        x0, a0 = self._pending.popleft()[:2]
        if boot is not None:
            x_boot, allowed = boot
            ret += discount * self._best(self._index(x_boot), allowed)
        return self._move(self._index(x0), a0, ret, x0)

    def _flush_pending(self) -> float:
        td = 0.0
        while self._pending:
            td = self._update_oldest()
        self._pending_boot = None
        return td

    def _apply(self, events) -> None:
        if events and self._option is not None and any(isinstance(e, (Merge, Prune)) for e in events):
            self._option = None  # its cell index is no longer valid
        if events:
            # U follows the rows (zeros when off), weighted by the counts before the events
            self.novelty_table = apply_events(self.novelty_table, self.visit_counts, events,
                                              fresh_value=self._novelty_init)[0]
            self.q_average_table = apply_events(self.q_average_table, self.visit_counts, events,
                                                fresh_value=self.q_init)[0]
            self.q_average_age = _ages_after(self.q_average_age, events)
            self.target_table = apply_events(self.target_table, self.visit_counts, events,
                                             fresh_value=self.q_init)[0]
            self.q_table, self.visit_counts = apply_events(self.q_table, self.visit_counts, events,
                                                          fresh_value=self.q_init)
            self._crossings = None  # counted on cells that no longer exist as they were
        if self.q_table.shape[0] != self.quantizer.K:  # pragma: no cover - invariant
            raise RuntimeError(f"Q-table has {self.q_table.shape[0]} rows but quantizer K={self.quantizer.K}")

    def _argmax(self, values: np.ndarray, mask) -> int:
        """The first best action of ``values`` (n,) over the allowed ones, in action space."""
        allowed = self._allowed(mask)
        if allowed is None:
            return int(np.argmax(values)) + self.action_start
        return int(np.argmax(np.where(allowed, values, -np.inf))) + self.action_start

    # ------------------------------------------------------------------ API
    @property
    def policy_table(self) -> np.ndarray:
        """The (K, n) table the greedy policy reads: Qbar with ``q_average``, else Q."""
        return self.q_average_table if self.q_average else self.q_table

    def greedy_action(self, obs, mask=None) -> int:
        """argmax_a of the policy table's row of assign(obs) (Q, or Qbar with ``q_average``)
        over the allowed actions (first maximum on ties)."""
        x = self._check_obs(obs)
        values = self.q_average_table[self._index(x)] if self.q_average else self._values(x)
        return self._argmax(values, mask)

    def act(self, obs, explore: bool = True, mask=None) -> int:
        """Epsilon-greedy action when ``explore`` (one uniform draw per call), else greedy;
        exploring greedy choices add the count bonus or the novelty values; a held action is
        returned while the state stays in its cell (module docstring)."""
        self._greedy_choice = False
        if explore and self._option is not None:
            if self._index(self._check_obs(obs)) == self._option[0]:
                return self._option[1] + self.action_start
        allowed = self._allowed(mask)
        if explore and self.rng.random() < self.epsilon:
            self._check_obs(obs)
            if allowed is None:
                return int(self.rng.integers(self.n_actions)) + self.action_start
            choices = np.flatnonzero(allowed)
            return int(choices[self.rng.integers(choices.size)]) + self.action_start
        if explore and (self.explore_bonus > 0.0 or self.novelty_bonus > 0.0):
            k = self._index(self._check_obs(obs))
            if self.novelty_bonus > 0.0:
                value = self.q_table[k] + self.novelty_table[k]
            else:
                value = self.q_table[k] + self.explore_bonus / np.sqrt(1.0 + self.visit_counts[k])
            if allowed is not None:
                value = np.where(allowed, value, -np.inf)
            return int(np.argmax(value)) + self.action_start
        self._greedy_choice = True
        if not explore:  # the greedy policy (Qbar with q_average)
            return self.greedy_action(obs, mask)
        return self._argmax(self._values(self._check_obs(obs)), mask)  # on Q, which is learnt

    def observe(self, obs, action, reward, next_obs, terminated, next_mask=None) -> float:
        """Learn from one transition (see module docstring); ``next_mask``: the action mask
        of ``next_obs`` (bootstrap over its allowed actions). Returns the TD error."""
        x = self._check_obs(obs, "obs")
        x2 = self._check_obs(next_obs, "next_obs")
        a = int(action) - self.action_start
        if not 0 <= a < self.n_actions:
            raise ObservationError(f"action must be in the action space, got {action!r}")
        if not np.isfinite(reward):
            raise ObservationError(f"reward must be finite, got {reward!r}")
        terminated = bool(terminated)
        if terminated and reward > 0:
            self._goal_seen = True
        if self.normalizer is not None:
            self.normalizer.update(x)
            self._version += 1
        allowed = self._allowed(next_mask)
        if self.n_step > 1:  # indices at update time, in _update_oldest
            td = self._n_step(x, a, float(reward), x2, terminated, allowed)
        else:
            k, k2 = self._index(x), self._index(x2)
            if self.hold_action:
                td = self._hold(x, k, a, float(reward), k2, terminated, allowed)
            elif self.soft_temperature > 0:
                td = self._soft_td(x, k, a, float(reward), x2, terminated, allowed)
            else:
                td = self._td(k, a, float(reward), k2, terminated, allowed, x)
            if self.conflict_split and k2 != k:
                self._count_crossing(k, a, k2, self._features(x))
        if self.replay is not None:
            self.replay.add(x, a, reward, x2, terminated, priority=abs(td))
            if self.replay_batch and len(self.replay) >= self.replay_batch:
                idx = self.replay.sample_indices(self.replay_batch, self.rng)
                ks = self._indices(self.replay.obs[idx])
                k2s = self._indices(self.replay.next_obs[idx])
                for i, k, k2 in zip(idx, ks, k2s):
                    self._td(int(k), int(self.replay.action[i]), float(self.replay.reward[i]), int(k2),
                             bool(self.replay.terminated[i]))
        if self.loop_split:
            self._track_loop(x, x2, terminated)
        self.steps += 1
        if self.vq_every and self.steps % self.vq_every == 0:
            if self.vq_replay_batch and self.replay is not None and len(self.replay) >= self.vq_replay_batch:
                if self.vq_priority > 0:
                    idx = self.replay.sample_prioritized(self.vq_replay_batch, self.rng, self.vq_priority)
                else:
                    idx = self.replay.sample_indices(self.vq_replay_batch, self.rng)
                states = self._features(self.replay.obs[idx])
            else:
                states = self._features(x)
            self._apply(self.quantizer.update(states, step_size=self.vq_step))
            self._version += 1
        return td

    def _track_loop(self, x: np.ndarray, x2: np.ndarray, terminated: bool) -> None:
        """Loop detection and loop splits (module docstring)."""
        greedy, self._greedy_choice = self._greedy_choice, False
        self._loop_step(self._loop, self._features(x), self._features(x2), greedy, terminated)

    def _loop_step(self, loop: "_LoopHistory", f: np.ndarray, f2: np.ndarray, greedy: bool,
                   terminated: bool) -> None:
        """One transition f -> f2 (features) of one episode's loop history ``loop``: a
        cycle closed ``loop_patience`` times in a row goes to ``quantizer.split_at``."""
        hist = loop.states
        if terminated or not greedy or self.episodes < self.loop_start:
            hist.clear()
            loop.run = (0, 0)
            if not terminated:
                hist.append(f2)
            return
        if not hist:
            hist.append(f)
        hist.append(f2)
        if self.loop_detect == "dwell":
            self._dwell_step(loop)
            return
        del hist[:-(self.loop_window + 1)]
        tol2 = self.loop_tol ** 2
        period = next((p for p in range(2, min(self.loop_window, len(hist) - 1) + 1)
                       if float(((f2 - hist[-1 - p]) ** 2).sum()) <= tol2), 0)
        if not period:
            loop.run = (0, 0)
            return
        run = loop.run[1] + 1 if loop.run[0] == period else 1
        loop.run = (period, run)
        if run < self.loop_patience:
            return
        self._split_cycle(loop, np.array(hist[-period:]))

    def _split_cycle(self, loop: "_LoopHistory", states: np.ndarray) -> None:
        """Hand a closed cycle's ``states`` to ``quantizer.split_at`` and restart the
        history at its newest state (both loop tests)."""
        events = self.quantizer.split_at(states)
        if events:
            self._apply(events)
            self._version += 1
        loop.states[:] = [loop.states[-1]]
        loop.run = (0, 0)

    def _dwell_step(self, loop: "_LoopHistory") -> None:
        """The dwell test of ``loop_detect = "dwell"`` on the greedy states of ``loop``
        (the newest last): ``loop_patience`` of them within ``loop_tol`` of their mean go to
        ``quantizer.split_at``, and the history restarts at the newest."""
        hist = loop.states
        del hist[:-self.loop_patience]
        if len(hist) < self.loop_patience:
            return
        states = np.array(hist)
        if float(((states - states.mean(axis=0)) ** 2).sum(axis=1).max()) <= self.loop_tol ** 2:
            self._split_cycle(loop, states)

    def _count_crossing(self, k: int, a: int, k2: int, f: np.ndarray) -> None:
        """Count a transition from cell k under action a into another cell k2, and add up
        the states it left from (conflict splits; only on a frozen codebook)."""
        if not getattr(self.quantizer, "frozen", True):
            return
        if self._crossings is None:
            K = self.q_table.shape[0]
            self._crossings = (np.zeros((K, self.n_actions, K)),
                               np.zeros((K, self.n_actions, K, f.size)))
        counts, sums = self._crossings
        counts[k, a, k2] += 1.0
        sums[k, a, k2] += f

    def _conflict_splits(self) -> None:
        """Split the crossing regions of greedy conflicts (module docstring)."""
        if self._crossings is None:
            return
        counts, sums = self._crossings
        K = counts.shape[0]
        cells = np.arange(K)
        greedy = np.argmax(self.q_table, axis=1)
        under_greedy = counts[cells, greedy]                      # (K, K) crossings
        succ = under_greedy.argmax(axis=1)
        seen = under_greedy[cells, succ] >= self.conflict_min
        states = []
        for j in np.flatnonzero(seen).tolist():
            k = int(succ[j])
            if k > j and seen[k] and succ[k] == j:
                for a, b in ((j, k), (k, j)):
                    states.append(sums[a, greedy[a], b] / counts[a, greedy[a], b])
        if states:
            events = self.quantizer.split_at(np.array(states))
            if events:
                self._apply(events)
                self._version += 1

    # ------------------------------------------------------------------ batched API
    def _check_batch(self, obs, what="obs") -> np.ndarray:
        x = np.asarray(obs, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ObservationError(f"{what} must have shape (N, {self.obs_dim}), got {x.shape}")
        if not np.isfinite(x.sum()):
            raise ObservationError(f"{what} contains NaN or inf")
        return x

    def check_batchable(self) -> None:
        """Raise ``AgentConfigError`` naming the options of this agent that the batched path
        (``act_batch`` / ``learn_batch``) does not implement."""
        unsupported = [name for name, on in (("hold_action", self.hold_action),
                                             ("replay_batch > 0", self.replay_batch > 0),
                                             ("use_action_mask", self.use_action_mask),
                                             ("n_step > 1", self.n_step > 1),
                                             ("conflict_split", self.conflict_split),
                                             ("soft_temperature > 0", self.soft_temperature > 0),
                                             ("novelty_bonus > 0", self.novelty_bonus > 0),
                                             ("q_average > 0", self.q_average > 0),
                                             ("target_every > 0", self.target_every > 0),
                                             ("plan_every > 0", self.plan_every > 0)) if on]
        if unsupported:
            raise AgentConfigError(
                f"act_batch / learn_batch do not implement {', '.join(unsupported)}; use the "
                "per-sample act / observe (camp train without --batched)")

    def _batch_indices(self, x: np.ndarray) -> np.ndarray:
        """Codevector indices (N,) of raw states x (N, d) for the batched path.

        For the squared Euclidean divergence of the VQ quantizers: argmin_k (||mu_k||^2 - 2
        x . mu_k), one (N, K) matrix product instead of the (N, K, d) difference array of
        ``assign`` (the same cell except where two codevectors are equidistant to rounding).
        The last call's result is reused while neither the states nor the codebook changed
        (``learn_batch`` gets the states ``act_batch`` just saw)."""
        cache = self._batch_cache
        if cache is not None and cache[0] == self._version and cache[1].shape == x.shape \
                and np.array_equal(cache[1], x):
            return cache[2]
        q = self.quantizer
        feats = self._features(x)
        if isinstance(q.divergence, SquaredEuclidean) and type(q)._assign_many is Quantizer._assign_many:
            mu = q.mu
            k = np.argmin((mu * mu).sum(axis=1) - 2.0 * (feats @ mu.T), axis=1)
        else:
            k = q._assign_many(feats)
        self._batch_cache = (self._version, x.copy(), k)
        return k

    def schedules(self, episode) -> tuple[np.ndarray, np.ndarray]:
        """(epsilon, alpha) arrays of the per-episode schedules at episode indices ``episode``
        (int array; episode e is the one started after e finished ones, so for the episode
        running now in the per-sample loop these are ``self.epsilon``, ``self.alpha``)."""
        e = np.asarray(episode, dtype=np.int64)
        if e.size and int(e.min()) < 0:
            raise ValueError(f"episode indices must be >= 0, got {e.min()}")
        table = self._schedule_table
        top = int(e.max()) + 1 if e.size else 0
        if top > table.shape[1]:  # the same Python float arithmetic as end_episode
            grow = range(table.shape[1], max(top, 2 * table.shape[1]))
            more = np.array([[self._epsilon_at(i) for i in grow],
                             [max(self.alpha_min, self.alpha0 * self.alpha_decay ** i) for i in grow]])
            table = self._schedule_table = np.concatenate([table, more.reshape(2, -1)], axis=1)
        return table[0, e], table[1, e]

    def greedy_actions(self, obs) -> np.ndarray:
        """argmax_a Q(assign(obs_i), a) for a batch obs (N, d); int array (N,) (first
        maximum on ties, as ``greedy_action``)."""
        if self.soft_temperature > 0:  # the blend, row by row
            return np.array([self.greedy_action(o) for o in self._check_batch(obs)], dtype=np.int64)
        k = self._batch_indices(self._check_batch(obs))
        return np.argmax(self.policy_table[k], axis=1) + self.action_start

    def act_batch(self, obs, explore: bool = True, episode=None) -> np.ndarray:
        """Epsilon-greedy actions (N,) for N states obs (N, d), from the agent's own generator.

        When ``explore``: N uniform draws u from ``self.rng``; robot i explores when u_i <
        epsilon (then, for the exploring robots in order, one uniform action each from the
        same generator), otherwise acts greedily (plus the count bonus ``explore_bonus /
        sqrt(1 + n[k, a])`` when that is > 0, as ``act``). ``episode`` (N,) ints: robot i
        explores with the epsilon of its own episode index (``schedules``), as that
        episode would in the per-sample loop; None: ``self.epsilon`` for all. For N = 1
        these are exactly the draws of ``act``, so one robot's batched training is the
        per-sample one. Without
        ``explore``: ``greedy_actions``. Which robots acted greedily (not exploring, no
        count bonus) is kept for loop detection in the next ``learn_batch``. Options the
        batched path lacks (held actions, action masks, replayed Q updates, n-step
        targets) raise ``AgentConfigError``.
        """
        self.check_batchable()
        x = self._check_batch(obs)
        k = self._batch_indices(x)
        value = self.q_table[k]
        if explore and self.explore_bonus > 0.0:
            value = value + self.explore_bonus / np.sqrt(1.0 + self.visit_counts[k])
        greedy = np.argmax(value, axis=1)
        if not explore:
            self._greedy_rows = np.ones(x.shape[0], dtype=bool)
            return greedy + self.action_start
        eps = self.epsilon if episode is None else self.schedules(episode)[0]
        explore_rows = np.flatnonzero(self.rng.random(x.shape[0]) < eps)
        greedy[explore_rows] = self.rng.integers(self.n_actions, size=explore_rows.size)
        # as act: a choice with the count bonus is not the greedy policy's
        self._greedy_rows = np.full(x.shape[0], self.explore_bonus == 0.0)
        self._greedy_rows[explore_rows] = False
        return greedy + self.action_start

    def learn_batch(self, obs, action, reward, next_obs, terminated, episode=None,
                    robot=None) -> np.ndarray:
        """Learn from N transitions at once; returns their TD errors (N,).

        obs, next_obs (N, d); action (N,) ints in the action space; reward (N,) finite;
        terminated (N,) bool (truncation bootstraps: pass False). The Q update equals the N
        per-sample updates of ``observe`` applied in row order, with one difference: every
        bootstrap target ``r_i + gamma (1 - terminated_i) max_a' Q[k'_i, a']`` is read from
        the table before the batch (a Jacobi sweep). A (cell, action) pair hit by m
        transitions with targets y_1..y_m (row order) and learning rates alpha_1..alpha_m
        therefore becomes::

            Q <- prod_j (1 - alpha_j) Q + sum_j alpha_j prod_{l > j} (1 - alpha_l) y_j

        exactly what m sequential updates give with those targets; its total step
        1 - prod_j (1 - alpha_j) stays below 1 however many robots share the pair (summing
        the m increments, as ``np.add.at`` of alpha * td would, overshoots once m alpha > 1,
        and plain fancy indexing keeps only one of them). ``episode`` (N,) ints: transition
        i learns with the alpha of its episode index (``schedules``); None: ``self.alpha``
        (with ``alpha_count`` the j-th row of a pair seen n times before takes at least
        1 / (1 + n + j - 1), as sequentially). Visit counts add m. The TD errors
        returned (and told to a value-aware quantizer) are ``y_i - Q_before[k_i, a_i]``.
        With ``normalize`` the Welford statistics take in the N states first, and all N
        are standardised with the result (per sample: each with the statistics up to it).

        With ``loop_split``, ``robot`` (N,) ints: the robot of each transition (its row in
        the last ``act_batch``, which says whether its action was greedy); each robot keeps
        its own loop history (dropped by ``end_episode(robot)``), and after the Q update
        the transitions go through loop detection in row order, each split applied before
        the next row is looked at (the per-sample rule per robot; the splits of one batch
        see the Q update of the whole batch).

        Then the replay buffer takes all N transitions (priority |TD|), ``steps`` advances
        by N, and the quantizer gets the states the per-sample path would have fed it over
        these N steps (the obs of every ``vq_every``-th transition, or ``vq_replay_batch``
        replayed states per due update) in one ``update_batch`` call (a quantizer without
        one gets ``update`` on the same states); its events are applied to the tables.
        """
        self.check_batchable()
        x = self._check_batch(obs, "obs")
        x2 = self._check_batch(next_obs, "next_obs")
        n = x.shape[0]
        a = np.asarray(action).astype(np.int64).reshape(-1) - self.action_start
        r = np.asarray(reward, dtype=float).reshape(-1)
        term = np.asarray(terminated, dtype=bool).reshape(-1)
        if x2.shape[0] != n or a.shape != (n,) or r.shape != (n,) or term.shape != (n,):
            raise ObservationError(f"learn_batch: obs {x.shape}, action {a.shape}, reward {r.shape}, "
                                   f"next_obs {x2.shape}, terminated {term.shape} must share N")
        if n == 0:
            return np.zeros(0)
        if np.any((a < 0) | (a >= self.n_actions)):
            raise ObservationError(f"actions must be in the action space, got {(a + self.action_start).tolist()}")
        if not np.isfinite(r).all():
            raise ObservationError(f"rewards must be finite, got {r.tolist()}")
        if self.normalizer is not None:
            self.normalizer.update(x)
            self._version += 1
        k = self._batch_indices(x)
        k2 = self._batch_indices(x2)
        target = np.where(term, r, r + self.gamma * self.q_table[k2].max(axis=1))
        flat = k * self.n_actions + a
        td = target - self.q_table.reshape(-1)[flat]
        # Q[pair] + sum_j alpha_j prod_{later l of the pair} (1 - alpha_l) td_j is the
        # docstring's update (td_j = y_j - Q[pair]); in pair order, the product is a
        # difference of a cumulative sum of log(1 - alpha)
        alpha = np.full(n, self.alpha) if episode is None else self.schedules(episode)[1]
        order = np.argsort(flat, kind="stable")
        fs = flat[order]
        last = np.searchsorted(fs, fs, side="right") - 1          # last row of each pair
        if self.alpha_count:  # the visits before each row: the table's plus the batch's
            before = self.visit_counts.reshape(-1)[fs] + (np.arange(n) - np.searchsorted(fs, fs))
            alpha = alpha.copy()
            alpha[order] = np.maximum(alpha[order], 1.0 / (1.0 + before))
        log_keep = np.cumsum(np.log1p(-np.minimum(alpha[order], 1.0 - 1e-12)))
        weight = np.empty(n)
        weight[order] = alpha[order] * np.exp(log_keep[last] - log_keep)
        size = self.q_table.size
        step = np.bincount(flat, weights=weight * td, minlength=size)
        self.q_table += step.reshape(self.q_table.shape)
        self.visit_counts += np.bincount(flat, minlength=size).reshape(self.q_table.shape)
        if self._value_aware:
            feats = self._features(x)
            if hasattr(self.quantizer, "observe_td_batch"):
                self.quantizer.observe_td_batch(feats, k, a, td)
            else:
                for xi, ki, ai, ti in zip(feats, k, a, td):
                    self.quantizer.observe_td(xi, int(ki), int(ai), float(ti))
        if self.loop_split:
            self._track_loops(x, x2, term, robot)
        if self.replay is not None:
            self.replay.add_batch(x, a, r, x2, term, np.abs(td))
        steps0 = self.steps
        self.steps += n
        if self.vq_every:
            due = self.steps // self.vq_every - steps0 // self.vq_every
            if due > 0:
                if self.vq_replay_batch and self.replay is not None and len(self.replay) >= self.vq_replay_batch:
                    m = due * self.vq_replay_batch
                    if self.vq_priority > 0:
                        idx = self.replay.sample_prioritized(m, self.rng, self.vq_priority)
                    else:
                        idx = self.replay.sample_indices(m, self.rng)
                    states = self._features(self.replay.obs[idx])
                else:  # the obs of transitions steps0+j+1 that are multiples of vq_every
                    rows = np.flatnonzero((steps0 + 1 + np.arange(n)) % self.vq_every == 0)
                    states = self._features(x[rows])
                update = getattr(self.quantizer, "update_batch", self.quantizer.update)
                events = update(states, step_size=self.vq_step)
                self._apply(events)
                self._version += 1
        return td

    def _track_loops(self, x: np.ndarray, x2: np.ndarray, terminated: np.ndarray,
                     robot) -> None:
        """Loop detection on the batched path (``learn_batch``), robot by robot."""
        if robot is None:
            raise ObservationError("learn_batch with loop_split needs robot= (the act_batch "
                                   "row of each transition)")
        robot = np.asarray(robot).astype(np.int64).reshape(-1)
        greedy = self._greedy_rows
        if robot.shape != (x.shape[0],) or robot.size and (
                robot.min() < 0 or robot.max() >= greedy.size):
            raise ObservationError(f"robot must be {x.shape[0]} rows of the last act_batch "
                                   f"(0..{greedy.size - 1}), got {robot.tolist()}")
        feats, feats2 = self._features(x), self._features(x2)
        for i, row in enumerate(robot.tolist()):
            loop = self._robot_loops.setdefault(row, _LoopHistory())
            self._loop_step(loop, feats[i], feats2[i], bool(greedy[row]), bool(terminated[i]))

    def _epsilon_at(self, e: int) -> float:
        """Epsilon of episode index ``e``: the decayed schedule, or 0 in a greedy probe."""
        if self.greedy_every and e % self.greedy_every == self.greedy_every - 1:
            return 0.0
        return max(self.epsilon_min, self.epsilon0 * self.epsilon_decay ** e)

    def end_episode(self, robot: int | None = None) -> None:
        """Advance the per-episode schedules of epsilon, alpha and beta (module docstring).
        ``robot``: on the batched path, the robot (index into ``act_batch``'s batch) whose
        episode ended; its loop history is dropped."""
        self._flush_pending()  # a truncated episode's pending n-step targets bootstrap
        self.episodes += 1
        self._option = None
        if self.conflict_split and self.episodes % self.conflict_every == 0 \
                and self.episodes >= self.conflict_start:
            self._conflict_splits()
        self._loop = _LoopHistory()
        if robot is not None:
            self._robot_loops.pop(int(robot), None)
        e = self.episodes
        if self.q_average:
            self.q_average_age += 1.0
            step = 1.0 / np.minimum(self.q_average_age, self.q_average)
            self.q_average_table += step[:, None] * (self.q_table - self.q_average_table)
        if self.target_every and not self.target_live and self._goal_seen:
            self.target_live = True  # target_start = "goal": the first copy
            self.target_table = self.q_table.copy()
        if self.target_every and e % self.target_every == 0:
            self.target_table = self.q_table.copy()
        if self.plan_every and not self.plan_live and self._goal_seen:
            self.plan_live = True  # plan_start = "goal": the first arrival
        self._goal_seen = False
        if self.plan_every and self.plan_live and e % self.plan_every == 0:
            self.plan()
        self.epsilon = self._epsilon_at(e)
        self.alpha = max(self.alpha_min, self.alpha0 * self.alpha_decay ** e)
        self.vq_step = self.vq_step0 * self.vq_step_decay ** e

    def plan(self) -> None:
        """Value iteration on the aggregate model of the replay buffer (module docstring):
        Q[k, a] of every (cell, action) the buffer holds moves ``plan_step`` of the way to
        the result of ``plan_sweeps`` sweeps of Q[k, a] = rbar[k, a] + gamma sum_k'
        P[k, a, k'] max_a' Q[k', a'], rbar the mean reward and P the share of (k, a)'s
        transitions that went on (did not terminate) to k'; the other pairs keep their Q
        and serve as the bootstrap."""
        n = len(self.replay)
        if n == 0:
            return
        K, A = self.q_table.shape
        buf = self.replay
        k = self._indices(buf.obs[:n])
        k2 = self._indices(buf.next_obs[:n])
        pair = k * A + buf.action[:n]
        count = np.bincount(pair, minlength=K * A).astype(float)
        seen = count > 0
        rbar = np.bincount(pair, weights=buf.reward[:n], minlength=K * A)
        rbar[seen] /= count[seen]
        go_on = ~buf.terminated[:n]
        model = coo_matrix((1.0 / count[pair[go_on]], (pair[go_on], k2[go_on])),
                           shape=(K * A, K)).tocsr()  # duplicates add up to the shares
        q = self.q_table.reshape(-1).copy()
        for _ in range(self.plan_sweeps):
            q[seen] = (rbar + self.gamma * (model @ q.reshape(K, A).max(axis=1)))[seen]
        if self.plan_step < 1.0:
            old = self.q_table.reshape(-1)
            q[seen] = old[seen] + self.plan_step * (q[seen] - old[seen])
        self.q_table = q.reshape(K, A)

    # ------------------------------------------------------------------ persistence
    def get_params(self) -> dict:
        return {
            "gamma": self.gamma, "alpha": self.alpha0, "alpha_decay": self.alpha_decay,
            "alpha_min": self.alpha_min, "epsilon": self.epsilon0, "epsilon_decay": self.epsilon_decay,
            "epsilon_min": self.epsilon_min, "vq_every": self.vq_every, "vq_step": self.vq_step0,
            "vq_step_decay": self.vq_step_decay, "normalize": self.normalize,
            "box_scale": self.box_scale,
            "replay_capacity": self.replay_capacity, "replay_batch": self.replay_batch,
            "vq_replay_batch": self.vq_replay_batch, "q_init": self.q_init,
            "vq_priority": self.vq_priority, "explore_bonus": self.explore_bonus,
            "hold_action": self.hold_action, "hold_max": self.hold_max,
            "use_action_mask": self.use_action_mask, "loop_split": self.loop_split,
            "loop_window": self.loop_window, "loop_tol": self.loop_tol,
            "loop_patience": self.loop_patience, "loop_start": self.loop_start,
            "loop_detect": self.loop_detect, "greedy_every": self.greedy_every,
            "n_step": self.n_step, "n_step_cut": self.n_step_cut,
            "conflict_split": self.conflict_split, "conflict_every": self.conflict_every,
            "conflict_min": self.conflict_min, "conflict_start": self.conflict_start,
            "alpha_count": self.alpha_count, "soft_temperature": self.soft_temperature,
            "novelty_bonus": self.novelty_bonus, "novelty_gamma": self.novelty_gamma,
            "q_average": self.q_average, "target_every": self.target_every,
            "target_start": self.target_start, "plan_every": self.plan_every,
            "plan_sweeps": self.plan_sweeps, "plan_step": self.plan_step,
            "plan_start": self.plan_start, "seed": self.seed,
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the whole agent (config, tables, quantizer, buffers, RNG states) to .npz."""
        box = self.observation_space
        config = {
            "format": _FORMAT,
            "agent": self.get_params(),
            "quantizer": {"name": self.quantizer.name, "params": self.quantizer.get_params()},
            "observation_space": {"low": box.low.tolist(), "high": box.high.tolist(), "dtype": str(box.dtype)},
            "action_space": {"n": self.n_actions, "start": self.action_start},
        }
        counters = {"epsilon": self.epsilon, "alpha": self.alpha, "vq_step": self.vq_step,
                    "episodes": self.episodes, "steps": self.steps,
                    "target_live": self.target_live, "goal_seen": self._goal_seen,
                    "plan_live": self.plan_live}
        arrays = {
            "config": json_array(config), "counters": json_array(counters),
            "rng": json_array(rng_to_json(self.rng)),
            "quantizer_rng": json_array(rng_to_json(self.quantizer.rng)),
            "q_table": self.q_table, "visit_counts": self.visit_counts,
        }
        if self.novelty_bonus > 0:
            arrays["novelty_table"] = self.novelty_table
        if self.q_average:
            arrays["q_average_table"] = self.q_average_table
            arrays["q_average_age"] = self.q_average_age
        if self.target_every:
            arrays["target_table"] = self.target_table
        arrays.update({f"quantizer/{k}": v for k, v in self.quantizer.get_state().items()})
        if self.normalizer is not None:
            arrays.update({f"normalizer/{k}": v for k, v in self.normalizer.get_state().items()})
        if self.replay is not None:
            arrays.update({f"replay/{k}": v for k, v in self.replay.get_state().items()})
        if self._crossings is not None:
            arrays["conflicts/counts"], arrays["conflicts/sums"] = self._crossings
        if self._robot_loops:  # batched checkpoints are taken mid-episode
            robots = sorted(self._robot_loops)
            loops = [self._robot_loops[r] for r in robots]
            arrays["loops/robots"] = np.array(robots, dtype=np.int64)
            arrays["loops/lengths"] = np.array([len(h.states) for h in loops], dtype=np.int64)
            arrays["loops/runs"] = np.array([h.run for h in loops], dtype=np.int64).reshape(-1, 2)
            arrays["loops/states"] = np.array([f for h in loops for f in h.states],
                                              dtype=float).reshape(-1, self.obs_dim)
        return save_npz(path, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "HybridQAgent":
        """Rebuild an agent saved by ``save``; continuing it equals never having stopped."""
        from gymnasium import spaces

        arrays = load_npz(path)
        check_agent_arrays(arrays, path)  # NaN / inf tables, out-of-range counters, RNG names
        config = read_json(arrays, "config", path)
        if not isinstance(config, dict) or config.get("format") != _FORMAT:
            raise CheckpointError(f"{path}: not a HybridQAgent checkpoint (format {config.get('format') if isinstance(config, dict) else None!r})")
        try:
            obs = config["observation_space"]
            box = spaces.Box(np.array(obs["low"], dtype=obs["dtype"]), np.array(obs["high"], dtype=obs["dtype"]),
                             dtype=obs["dtype"])
            act = spaces.Discrete(config["action_space"]["n"], start=config["action_space"]["start"])
            quant = make_quantizer(config["quantizer"]["name"], **config["quantizer"]["params"])
            agent = cls(box, act, quant, **config["agent"])
            sub = lambda prefix: {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}
            quant.set_state(sub("quantizer/"))
            if agent.normalizer is not None:
                agent.normalizer.set_state(sub("normalizer/"))
            if agent.replay is not None:
                agent.replay.set_state(sub("replay/"))
            agent.rng = rng_from_json(read_json(arrays, "rng", path))
            quant.set_rng(rng_from_json(read_json(arrays, "quantizer_rng", path)))
            counters = read_json(arrays, "counters", path)
            agent.epsilon, agent.alpha, agent.vq_step = counters["epsilon"], counters["alpha"], counters["vq_step"]
            agent.episodes, agent.steps = int(counters["episodes"]), int(counters["steps"])
            # checkpoints older than target_start hold neither flag: they started at once
            live = counters.get("target_live", agent.target_start == "start")
            seen = counters.get("goal_seen", False)
            planning = counters.get("plan_live", agent.plan_start == "start")
            for key, value in (("target_live", live), ("goal_seen", seen), ("plan_live", planning)):
                if not isinstance(value, bool):
                    raise CheckpointError(f"{path}: counters.{key} = {value!r}: must be true or false")
            agent.target_live, agent._goal_seen, agent.plan_live = live, seen, planning
            def stored(key, on=True, off=None):  # an option's saved array, or its "off" value
                return np.asarray(arrays[key], dtype=float).copy() if on else off

            agent.q_table, agent.visit_counts = stored("q_table"), stored("visit_counts")
            q = agent.q_table
            agent.novelty_table = stored("novelty_table", agent.novelty_bonus > 0, np.zeros_like(q))
            agent.q_average_table = stored("q_average_table", agent.q_average > 0, q.copy())
            agent.q_average_age = stored("q_average_age", agent.q_average > 0, np.zeros(quant.K))
            agent.target_table = stored("target_table", agent.target_every > 0, q.copy())
            if "conflicts/counts" in arrays:
                agent._crossings = _crossings_from_arrays(arrays, (quant.K, agent.n_actions,
                                                                   quant.K, agent.obs_dim), path)
            if "loops/robots" in arrays:
                agent._robot_loops = _loops_from_arrays(arrays, agent.obs_dim, path)
        except CheckpointError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"{path}: inconsistent checkpoint ({type(exc).__name__}: {exc})") from None
        if agent.q_table.shape != (quant.K, agent.n_actions) or agent.visit_counts.shape != agent.q_table.shape \
                or agent.novelty_table.shape != agent.q_table.shape \
                or agent.q_average_table.shape != agent.q_table.shape \
                or agent.q_average_age.shape != (quant.K,) \
                or agent.target_table.shape != agent.q_table.shape:
            raise CheckpointError(f"{path}: q_table shape {agent.q_table.shape} does not match K={quant.K}")
        if (agent.q_average_age < 0).any():
            raise CheckpointError(f"{path}: entry 'q_average_age' holds negative ages")
        return agent
