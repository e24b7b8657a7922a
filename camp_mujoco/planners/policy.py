"""The map-aware planners as policies: the one place that builds them (for the sweeps'
evaluation and for the recorders, ``camp video`` / ``camp record``)."""

from __future__ import annotations

__all__ = ["PLANNERS", "planner_policy"]

#: Planner names: A* (network-blind shortest path) and the NDT oracle.
PLANNERS = ("astar", "oracle")


def planner_policy(name: str, env):
    """The map-aware planner ``name`` (`PLANNERS`) as a policy ``obs -> action`` for
    ``env`` (a CampNav env; the planner reads its layout, radio map and reward). The oracle
    is solved here on the kinematic decision model: 5-60 s per scenario on this 2-core
    machine, and its evaluation simulates every start twice, so it is the slowest planner
    to evaluate. Raises ``ValueError`` for another name."""
    if name == "astar":
        from camp_mujoco.planners.astar import AStarPolicy

        return AStarPolicy(env)
    if name != "oracle":
        raise ValueError(f"planner {name!r}: use one of {', '.join(PLANNERS)}")
    from camp_mujoco.planners.decision_model import DecisionModel
    from camp_mujoco.planners.oracle import OraclePolicy, solve_oracle

    u = env.unwrapped
    model = DecisionModel.from_backend("kinematic", step_length=u.step_length,
                                       params=u.robot_params)
    solution = solve_oracle(u.layout, u.radio_map, u.scenario.radio_config, model,
                            weights=u.reward_weights, params=u.reward_params)
    return OraclePolicy(env, solution)
