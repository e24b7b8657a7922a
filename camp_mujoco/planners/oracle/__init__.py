"""The NDT oracle: the best policy we can compute for the CAMP reward on the known radio map.

A planner that knows everything the learner does not: the occupancy grid, the radio map,
the robot's decision model and the exact env dynamics. It has two parts.

**1. Value iteration** (`solve_oracle`) on a finite MDP whose state is

    (grid cell of the robot, heading index it is settled on, serving cell)

and whose actions are the 8 headings, for the env's own reward (eq. 4.1-4.2, same weights,
same constants, the terms of `envs.reward.reward_terms_batch`), undiscounted, like the
evaluation. A transition translates the tabulated
decision path of (heading, action) (`DecisionModel`) to the cell centre, checks it against
the inflated occupancy grid (grown by half a cell diagonal, so a path free from the centre
is free from anywhere in the cell), measures the radio at the env's own samples (every
40 ms; ``radio_stride=1``) and runs the A3 rule (hysteresis, offset, time-to-trigger) on
them (`camp_mujoco.radio.handover.a3_along_paths`, equal to `A3HandoverTracker`). The goal counts within its
tolerance plus half a cell diagonal (``goal_margin``), so that a transition the model calls
non-terminal does not reach the goal from anywhere in the cell either. The progress term of
R_delay is taken between the centres of the start and landing cells (so it telescopes on the
discrete MDP); everything else is the env's reward. Terminal transitions reach the goal
(+100) or collide (-100). ``robust=True`` (not the default) counts a transition's handovers
as the worst case over the paths from the cell's centre and its four corners.

**2. The policy** (`OraclePolicy`) acts on the real env. At every decision it simulates the
next two decisions exactly (all 8 x 8), from the env's true state (pose, yaw, serving cell
and A3 timers), with `EnvReplica` (the env's own task model, `envs.task_model`, 8 and then
64 decisions per vectorised call: the same numbers as ``env.step`` on the kinematic env),
and adds the
value function at the landing pose, re-based from the cell centre to the pose
(`OracleSolution.value_from_pose`). On the kinematic env it also plans before acting
(*fortified*): at its first decision it simulates its own closed-loop rollout and the A*
baseline's (`AStarPolicy`) to termination or truncation in the replica, follows the better
action sequence, and re-plans only if the env ever leaves the predicted states. The env is
deterministic and the replica exact, so the oracle's return from a start is
``max(own rollout, A*)`` and never below A*'s.

The measured root cause of an earlier oracle's loss to A* and the ablation that led to this design:
``docs/oracle_history.md``.

**Residual mismatch** of the value function (the lookahead makes the next two decisions
exact; later ones are only as good as ``V``): the robot's offset inside its cell (the MDP
plans from the centre; the progress is re-based for the tail, but the A3 margins, the goal
test and the signal term are the centre's), the heading error a reversal leaves (the MDP
assumes every decision starts settled on a compass heading; a reversal ends about 12
degrees short), A3 timers (reset at each decision in the MDP; the env carries them), and the
radio samples of a decision cut short by the goal or a collision (the MDP keeps its fixed
sample times). The value at a start is therefore an estimate of what the policy achieves,
not a bound. The policy is an upper reference, not a proven optimum: on a 6 x 5 m test map
(0.25 m cells) it matches or beats the best of all 8**4 action sequences in the env (within
0.001) and comes within 0.25 of the best of all 8**5 (``tests/planners/test_oracle.py``).
On the MuJoCo env the replica is only a model (the backends agree to about 0.13 m over 10
decisions), so the policy runs the lookahead closed-loop there, without the fortification.

Modules: `mdp` (the discretised MDP, `oracle_mdp`), `solver` (value iteration,
`solve_oracle`, `OracleSolution`), `policy` (`OraclePolicy`).
"""

from camp_mujoco.planners.oracle.mdp import oracle_mdp
from camp_mujoco.planners.oracle.policy import OraclePolicy
from camp_mujoco.planners.oracle.solver import OracleSolution, solve_oracle

__all__ = ["OracleSolution", "OraclePolicy", "oracle_mdp", "solve_oracle"]
