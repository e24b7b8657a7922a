"""Evaluation metrics of CAMP episodes, as pure functions with array contracts.

An episode is described by the ``info`` dicts a `CampNavEnv` returns from each ``step``
(in order); nothing here runs an environment. Every method is scored the same way, under
the thesis's "full" reward (all terms weighted 1), whatever weights it was trained with.

Link metrics (what a user of the robot's 5G link sees along the path): the time-weighted
mean and 5th percentile of the downlink throughput at the env's radio samples (every 40 ms,
each weighted by the time it stands for), the time in outage (throughput 0: SINR below
-10 dB), the time below -100 dBm, the handover count and the user-plane interruption the
handovers cause, ``handovers * handover_interruption_s``. The per-handover interruption is
a parameter, default `HANDOVER_INTERRUPTION_S` = 40 ms, the value of the project's radio
reference notes (RADIO.md, "Handover": "Interruption per handover: treat as a parameter,
default about 40 ms, swept 20-80 ms"); the requirement it stands for is the handover
interruption time of 3GPP TS 38.133 §6.1.1.2.2 (NR FR1 - NR FR1 handover). The
interruption is linear in it, so other values rescale the column.

Aggregation follows the RL-statistics practice of reporting the interquartile mean (IQM)
with a 95 % bootstrap confidence interval over independent seeds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

__all__ = ["EpisodeMetrics", "episode_metrics", "iqm", "iqm_ci", "iqm_difference_ci",
           "fraction_of_oracle", "full_return",
           "weighted_percentile", "link_metrics", "POOR_RSRP_DBM", "HANDOVER_INTERRUPTION_S",
           "THROUGHPUT_PERCENTILE"]

#: RSRP below which the link counts as poor [dBm] (3GPP quality bands: poor < -100).
POOR_RSRP_DBM = -100.0
#: User-plane interruption of one handover [s] (see the module docstring for the source).
HANDOVER_INTERRUPTION_S = 0.040
#: The low percentile of the throughput reported per episode [%] ("5th-percentile rate").
THROUGHPUT_PERCENTILE = 5.0


@dataclass(frozen=True)
class EpisodeMetrics:
    """Per-episode metrics.

    Attributes:
        success: the goal was reached.
        collision: the episode ended in a collision.
        decisions: number of decisions taken.
        time_s: simulated time of the episode [s] (to the goal when successful).
        path_length_m: distance driven [m].
        relative_path_length: path length over the shortest collision-free path from the
            start (NaN when the episode failed or no shortest length was given).
        mean_rsrp_dbm: time-weighted mean serving RSRP along the path [dBm].
        min_rsrp_dbm: minimum serving RSRP along the path [dBm].
        time_below_poor_s: time spent with serving RSRP below `POOR_RSRP_DBM` [s].
        handovers: number of A3 handovers.
        full_return: undiscounted return under the full reward (all terms weighted 1).
        mean_throughput_mbps: time-weighted mean downlink throughput of the serving cell
            along the path [Mbit/s] (NaN when the infos carry no ``path_throughput_mbps``).
        p5_throughput_mbps: time-weighted 5th percentile of that throughput [Mbit/s]: the
            rate the link met or beat for 95 % of the time (NaN likewise).
        outage_time_s: time with zero throughput (SINR below -10 dB) [s] (NaN likewise).
        handover_interruption_s: ``handovers * handover_interruption_s`` [s], the time the
            handovers interrupt the user plane.
    """

    success: bool
    collision: bool
    decisions: int
    time_s: float
    path_length_m: float
    relative_path_length: float
    mean_rsrp_dbm: float
    min_rsrp_dbm: float
    time_below_poor_s: float
    handovers: int
    full_return: float
    mean_throughput_mbps: float = float("nan")
    p5_throughput_mbps: float = float("nan")
    outage_time_s: float = float("nan")
    handover_interruption_s: float = float("nan")

    def as_dict(self) -> dict:
        return asdict(self)


def full_return(infos: Sequence[dict]) -> float:
    """Sum over decisions of R_delay + R_signal + R_handover (weights 1, 1, 1)."""
    return float(sum(i["reward_delay"] + i["reward_signal"] + i["reward_handover"]
                     for i in infos))


def weighted_percentile(values, weights, q: float) -> float:
    """The ``q``-th percentile (0..100) of ``values`` (N,) with non-negative ``weights`` (N,)
    (e.g. the time each sample stands for): the smallest value ``v`` such that the weight of
    the samples ``<= v`` is at least ``q`` % of the total (the inverse of the weighted
    empirical CDF, no interpolation; q = 0 gives the smallest value of positive weight).
    NaN when the total weight is 0."""
    x = np.asarray(values, float).ravel()
    w = np.asarray(weights, float).ravel()
    if x.shape != w.shape:
        raise ValueError(f"values and weights differ in shape: {x.shape} vs {w.shape}")
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"percentile q must be in [0, 100], got {q!r}")
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite and >= 0")
    keep = w > 0
    x, w = x[keep], w[keep]
    if not x.size:
        return float("nan")
    order = np.argsort(x, kind="stable")
    x, cum = x[order], np.cumsum(w[order])
    target = q / 100.0 * cum[-1]
    i = int(np.searchsorted(cum, target * (1.0 - 1e-12), side="left"))
    return float(x[min(i, len(x) - 1)])


def link_metrics(throughput_mbps, dt_s, handovers: int,
                 handover_interruption_s: float = HANDOVER_INTERRUPTION_S,
                 percentile: float = THROUGHPUT_PERCENTILE) -> dict[str, float]:
    """Throughput and interruption metrics of one path.

    Args:
        throughput_mbps: (S,) serving-cell throughput at each radio sample [Mbit/s], or
            None when unknown (the throughput fields are then NaN).
        dt_s: (S,) time each sample stands for [s] (0 for padding).
        handovers: handovers along the path.
        handover_interruption_s: user-plane interruption per handover [s], >= 0.
        percentile: the low percentile reported as ``p5_throughput_mbps`` [%].

    Returns:
        ``{"mean_throughput_mbps", "p5_throughput_mbps", "outage_time_s",
        "handover_interruption_s"}`` (the `EpisodeMetrics` fields of the same names).
    """
    interruption = float(handover_interruption_s)
    if not math.isfinite(interruption) or interruption < 0:
        raise ValueError(f"handover_interruption_s must be finite and >= 0 [s], "
                         f"got {handover_interruption_s!r}")
    out = {"mean_throughput_mbps": float("nan"), "p5_throughput_mbps": float("nan"),
           "outage_time_s": float("nan"), "handover_interruption_s": handovers * interruption}
    if throughput_mbps is None:
        return out
    rate = np.asarray(throughput_mbps, float).ravel()
    dt = np.asarray(dt_s, float).ravel()
    if rate.shape != dt.shape:
        raise ValueError(f"throughput and dt differ in length: {rate.shape} vs {dt.shape}")
    total = dt.sum()
    out["mean_throughput_mbps"] = (float((rate * dt).sum() / total) if total > 0
                                   else float(rate.mean()))
    out["p5_throughput_mbps"] = (weighted_percentile(rate, dt, percentile) if total > 0
                                 else float(np.percentile(rate, percentile, method="lower")))
    out["outage_time_s"] = float(dt[rate <= 0.0].sum())
    return out


def episode_metrics(infos: Sequence[dict], shortest_length_m: float | None = None,
                    poor_rsrp_dbm: float = POOR_RSRP_DBM,
                    handover_interruption_s: float = HANDOVER_INTERRUPTION_S) -> EpisodeMetrics:
    """Metrics of one episode from its step ``info`` dicts (at least one step).

    Each info must carry the env's ``reward_*`` terms, ``handovers``, ``distance_m``,
    ``time_s``, ``is_success``, ``collided``, ``path_serving_rsrp_dbm`` (S,) and
    ``path_dt_s`` (S,). The throughput metrics need ``path_throughput_mbps`` (S,) in every
    info (the env does not report it; `evaluation.run_episode` adds it); without it they
    are NaN. ``handover_interruption_s``: interruption per handover [s] (see
    `link_metrics`).
    """
    if not infos:
        raise ValueError("an episode needs at least one step")
    last = infos[-1]
    rsrp = np.concatenate([np.asarray(i["path_serving_rsrp_dbm"], float) for i in infos])
    dt = np.concatenate([np.asarray(i["path_dt_s"], float) for i in infos])
    if rsrp.shape != dt.shape:
        raise ValueError(f"path_serving_rsrp_dbm and path_dt_s differ in length: "
                         f"{rsrp.shape} vs {dt.shape}")
    total = dt.sum()
    mean_rsrp = float((rsrp * dt).sum() / total) if total > 0 else float(rsrp.mean())
    handovers = int(sum(i["handovers"] for i in infos))
    rates = None
    if all("path_throughput_mbps" in i for i in infos):
        rates = np.concatenate([np.asarray(i["path_throughput_mbps"], float) for i in infos])
    link = link_metrics(rates, dt, handovers, handover_interruption_s)
    success = bool(last["is_success"])
    length = float(last["distance_m"])
    relative = (length / shortest_length_m
                if success and shortest_length_m is not None and shortest_length_m > 0
                else float("nan"))
    return EpisodeMetrics(
        success=success,
        collision=bool(last["collided"]),
        decisions=len(infos),
        time_s=float(last["time_s"]),
        path_length_m=length,
        relative_path_length=float(relative),
        mean_rsrp_dbm=mean_rsrp,
        min_rsrp_dbm=float(rsrp.min()),
        time_below_poor_s=float(dt[rsrp < poor_rsrp_dbm].sum()),
        handovers=handovers,
        full_return=full_return(infos),
        **link,
    )


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50 % (``trim_mean(x, 0.25)``)."""
    return float(stats.trim_mean(np.asarray(values, float).ravel(), 0.25))


def fraction_of_oracle(method_iqm: float, oracle_iqm: float) -> float:
    """A method's full-reward return as a fraction of the oracle's, both as IQMs of the
    same kind of sample: ``method_iqm / oracle_iqm``, NaN unless ``oracle_iqm > 0`` (a
    ratio to a non-positive reference means nothing).

    The one definition of every table's "fraction of oracle": in ``camp benchmark`` the
    IQM over seeds of each seed's mean return on the fixed evaluation starts (the oracle,
    deterministic, has one seed: its mean return); in ``camp run`` (one training seed) the
    IQM over the evaluation starts of the per-start return. 1.0 is the oracle's return.
    """
    method_iqm, oracle_iqm = float(method_iqm), float(oracle_iqm)
    if not math.isfinite(oracle_iqm) or oracle_iqm <= 0:
        return float("nan")
    return method_iqm / oracle_iqm


def iqm_ci(values: np.ndarray, confidence: float = 0.95, n_resamples: int = 2000,
           seed: int = 0) -> tuple[float, float, float]:
    """IQM and its percentile-bootstrap confidence interval over ``values`` (n,), e.g. one
    score per seed. Returns ``(iqm, low, high)``; with fewer than 2 values the interval is
    the point itself."""
    x = np.asarray(values, float).ravel()
    point = iqm(x)
    if len(x) < 2 or np.all(x == x[0]):
        return point, point, point
    res = stats.bootstrap((x,), lambda s, axis: stats.trim_mean(s, 0.25, axis=axis),
                          confidence_level=confidence, n_resamples=n_resamples,
                          method="percentile", random_state=np.random.default_rng(seed))
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)


def iqm_difference_ci(a: np.ndarray, b: np.ndarray, confidence: float = 0.95,
                      n_resamples: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """IQM(a) - IQM(b) for two independent samples (e.g. one score per seed of two
    methods) and its percentile-bootstrap CI, each sample resampled on its own. Returns
    ``(difference, low, high)``; with fewer than 2 values in either sample, or no spread,
    the interval is the point itself."""
    x, y = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    point = iqm(x) - iqm(y)
    if min(len(x), len(y)) < 2 or (np.all(x == x[0]) and np.all(y == y[0])):
        return point, point, point
    res = stats.bootstrap((x, y), lambda s, t, axis: (stats.trim_mean(s, 0.25, axis=axis)
                                                      - stats.trim_mean(t, 0.25, axis=axis)),
                          confidence_level=confidence, n_resamples=n_resamples,
                          method="percentile", paired=False,
                          random_state=np.random.default_rng(seed))
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)


def paired_mean_difference_ci(a: np.ndarray, b: np.ndarray, confidence: float = 0.95,
                              n_resamples: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """mean(a - b) over paired scores (n,) (e.g. two candidates on the same (scenario, seed)
    runs) and its percentile-bootstrap CI, the pairs resampled together. Returns
    ``(difference, low, high)``; with fewer than 2 pairs, or no spread in the differences,
    the interval is the point itself. Raises ValueError when a and b differ in length."""
    x, y = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"paired scores need equal lengths, got {len(x)} and {len(y)}")
    d = x - y
    point = float(d.mean()) if len(d) else float("nan")
    if len(d) < 2 or np.all(d == d[0]):
        return point, point, point
    res = stats.bootstrap((d,), np.mean, confidence_level=confidence, n_resamples=n_resamples,
                          method="percentile", random_state=np.random.default_rng(seed))
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)
