"""The CAMP reward of the thesis (eq. 4.1 and 4.2), as pure functions.

    R = alpha * R_delay + beta * R_signal + gamma * R_handover                     (4.2)

R_delay (eq. 4.1)::

    +100                          if the goal is reached during the decision
    -100                          if the robot collided
    -r_dist - epsilon             otherwise

with ``r_dist = (d_after - d_before) / step_length``, the change of the Euclidean distance to
the goal over the decision in units of the nominal step (so a full step straight at the goal
gives r_dist = -1 and R_delay = 1 - epsilon; a full step away gives -1 - epsilon). Its sum
over an episode telescopes to the total progress, the same for every path between the same
two points, so what distinguishes paths in R_delay is ``epsilon`` per decision: the time term.

R_signal: the thesis's "normalised, squared and scaled (by 0.1)" RSRP. With the serving
cell's RSRP normalised as ``q = clip((rsrp - floor) / (ceiling - floor), 0, 1)`` over a fixed
band (default -120..-60 dBm, the same for every scenario so returns are comparable)::

    R_signal = 0.1 * (q**2 - 1)          in [-0.1, 0]

that is the thesis's ``0.1 q^2`` minus its maximum. The shift is our choice: a positive signal
term would pay an agent for lingering in good coverage instead of reaching the goal; shifted,
it is a per-decision penalty that vanishes at excellent signal. The RSRP is averaged over the
control ticks of the decision (the robot's exposure along the path, not one sample).

R_handover: ``-10`` for every serving-cell change the A3 rule (hysteresis, offset,
time-to-trigger) decides along the decision's path.

The thesis scores every method with the "full" reward, all terms weighted 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RewardWeights", "RewardParams", "FULL_REWARD", "reward_terms", "reward_terms_batch",
           "combine"]


@dataclass(frozen=True)
class RewardWeights:
    """Trade-off weights (alpha, beta, gamma) of eq. 4.2."""

    delay: float = 1.0
    signal: float = 1.0
    handover: float = 1.0

    def __post_init__(self) -> None:
        for name in ("delay", "signal", "handover"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"RewardWeights.{name} must be finite and >= 0, got {value!r}")


#: The weights the thesis uses to score every method (§4.2.2, Fig. 5.15).
FULL_REWARD = RewardWeights(1.0, 1.0, 1.0)


@dataclass(frozen=True)
class RewardParams:
    """Constants of the reward terms.

    Attributes:
        goal_reward: R_delay when the goal is reached.
        collision_penalty: R_delay on collision (a positive number, subtracted).
        time_penalty: epsilon of eq. 4.1, per decision.
        signal_scale: the thesis's 0.1.
        rsrp_floor_dbm, rsrp_ceiling_dbm: the normalisation band of R_signal [dBm].
        handover_penalty: the thesis's 10, per handover.
    """

    goal_reward: float = 100.0
    collision_penalty: float = 100.0
    time_penalty: float = 0.05
    signal_scale: float = 0.1
    rsrp_floor_dbm: float = -120.0
    rsrp_ceiling_dbm: float = -60.0
    handover_penalty: float = 10.0

    def __post_init__(self) -> None:
        for name in ("goal_reward", "collision_penalty", "time_penalty", "signal_scale",
                     "handover_penalty"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"RewardParams.{name} must be finite and >= 0, got {value!r}")
        if not self.rsrp_floor_dbm < self.rsrp_ceiling_dbm:
            raise ValueError(f"RewardParams.rsrp_floor_dbm ({self.rsrp_floor_dbm}) must be below "
                             f"rsrp_ceiling_dbm ({self.rsrp_ceiling_dbm})")


def reward_terms_batch(*, distance_before, distance_after, step_length: float, reached_goal,
                       collided, mean_rsrp_dbm, handovers,
                       params: RewardParams = RewardParams()) -> dict[str, np.ndarray]:
    """The three unweighted terms for N decisions at once: every argument but
    ``step_length`` and ``params`` is an array of shape (N,) (or broadcastable to it).

    Args:
        distance_before, distance_after: (N,) distance to the goal at the start and end of
            each decision [m].
        step_length: nominal step of one decision [m] (normalises the progress).
        reached_goal: (N,) bool, the goal was reached during the decision.
        collided: (N,) bool, the robot hit an obstacle (wins over reached_goal).
        mean_rsrp_dbm: (N,) serving-cell RSRP averaged over the decision's path [dBm].
        handovers: (N,) int, A3 handovers during the decision.

    Returns:
        ``{"delay": (N,), "signal": (N,), "handover": (N,)}`` float64 arrays. Element-wise
        only, so each decision's terms are independent of the batch. Given one decision as
        Python floats (``distance_before`` a float), the same numbers as Python floats.
    """
    if type(distance_before) is float:  # one decision in Python floats: the same numbers
        if collided:
            delay = -params.collision_penalty
        elif reached_goal:
            delay = params.goal_reward
        else:
            delay = -(distance_after - distance_before) / step_length - params.time_penalty
        q = (mean_rsrp_dbm - params.rsrp_floor_dbm) / (params.rsrp_ceiling_dbm
                                                      - params.rsrp_floor_dbm)
        q = min(max(q, 0.0), 1.0)
        return {"delay": float(delay), "signal": params.signal_scale * (q * q - 1.0),
                "handover": -params.handover_penalty * float(handovers)}
    delay = np.subtract(distance_after, distance_before)
    delay = -delay / step_length - params.time_penalty
    delay = np.where(collided, -params.collision_penalty,
                     np.where(reached_goal, params.goal_reward, delay))
    span = params.rsrp_ceiling_dbm - params.rsrp_floor_dbm
    q = np.subtract(mean_rsrp_dbm, params.rsrp_floor_dbm) / span
    q = np.minimum(np.maximum(q, 0.0), 1.0)  # np.clip's numbers, without its overhead
    signal = params.signal_scale * (q * q - 1.0)
    handover = -params.handover_penalty * np.asarray(handovers, dtype=float)
    return {"delay": delay, "signal": signal, "handover": handover}


def reward_terms(*, distance_before: float, distance_after: float, step_length: float,
                 reached_goal: bool, collided: bool, mean_rsrp_dbm: float, handovers: int,
                 params: RewardParams = RewardParams()) -> dict[str, float]:
    """The three unweighted terms for one decision (`reward_terms_batch` for N = 1).

    Args:
        distance_before, distance_after: distance to the goal at the start and end of the
            decision [m].
        step_length: nominal step of one decision [m] (normalises the progress).
        reached_goal: the goal was reached during the decision.
        collided: the robot hit an obstacle during the decision (wins over reached_goal).
        mean_rsrp_dbm: serving-cell RSRP averaged over the decision's path [dBm].
        handovers: number of A3 handovers during the decision.

    Returns:
        ``{"delay": R_delay, "signal": R_signal, "handover": R_handover}``.
    """
    terms = reward_terms_batch(distance_before=distance_before, distance_after=distance_after,
                               step_length=step_length, reached_goal=reached_goal,
                               collided=collided, mean_rsrp_dbm=mean_rsrp_dbm,
                               handovers=handovers, params=params)
    return {key: float(value) for key, value in terms.items()}


def combine(terms: dict[str, float], weights: RewardWeights) -> float:
    """The weighted sum of eq. 4.2 (floats, or (N,) arrays of `reward_terms_batch`)."""
    return (weights.delay * terms["delay"] + weights.signal * terms["signal"]
            + weights.handover * terms["handover"])
