"""Evaluation metrics of CAMP episodes, as pure functions with array contracts.

An episode is described by the ``info`` dicts a `CampNavEnv` returns from each ``step``
(in order); nothing here runs an environment. Every method is scored the same way, under
the thesis's "full" reward (all terms weighted 1), whatever weights it was trained with.

Aggregation follows the RL-statistics practice of reporting the interquartile mean (IQM)
with a 95 % bootstrap confidence interval over independent seeds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

__all__ = ["EpisodeMetrics", "episode_metrics", "iqm", "iqm_ci", "iqm_difference_ci", "full_return"]

#: RSRP below which the link counts as poor [dBm] (3GPP quality bands: poor < -100).
POOR_RSRP_DBM = -100.0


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

    def as_dict(self) -> dict:
        return asdict(self)


def full_return(infos: Sequence[dict]) -> float:
    """Sum over decisions of R_delay + R_signal + R_handover (weights 1, 1, 1)."""
    return float(sum(i["reward_delay"] + i["reward_signal"] + i["reward_handover"]
                     for i in infos))


def episode_metrics(infos: Sequence[dict], shortest_length_m: float | None = None,
                    poor_rsrp_dbm: float = POOR_RSRP_DBM) -> EpisodeMetrics:
    """Metrics of one episode from its step ``info`` dicts (at least one step).

    Each info must carry the env's ``reward_*`` terms, ``handovers``, ``distance_m``,
    ``time_s``, ``is_success``, ``collided``, ``path_serving_rsrp_dbm`` (S,) and
    ``path_dt_s`` (S,).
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
        handovers=int(sum(i["handovers"] for i in infos)),
        full_return=full_return(infos),
    )


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50 % (``trim_mean(x, 0.25)``)."""
    return float(stats.trim_mean(np.asarray(values, float).ravel(), 0.25))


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
