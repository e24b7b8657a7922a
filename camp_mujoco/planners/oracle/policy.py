"""The oracle as a policy on the real env: the exact two-step lookahead on `EnvReplica`
plus the value function, fortified against A* on the kinematic env (see the package
docstring)."""

from __future__ import annotations

import math

import numpy as np

from camp_mujoco.planners.oracle.solver import OracleSolution

__all__ = ["OraclePolicy"]


class OraclePolicy:
    """The oracle as a policy for a CampNav env (see the module docstring).

    It is privileged by design: it reads the robot's pose, serving cell and A3 timers from
    the env and simulates decisions with `EnvReplica`.

    Args:
        env: the CampNav env (wrapped or not) the policy acts in.
        solution: `solve_oracle` for that env's scenario and reward.
        fortify: on the kinematic env, plan the episode in the replica at its first
            decision and follow the better of the policy's own rollout and A*'s (default
            True). Ignored on other backends.
        depth: exact decisions simulated before the value function takes over (default 2:
            64 + 8 simulated decisions per step).

    Attributes:
        plans: one entry per (re-)plan: ``(own return, A* return, chosen)``, chosen
            ``"oracle"`` or ``"astar"`` (what the fortification did; the own return is
            ``-inf`` when its rollout was cut because it could no longer beat A*).
    """

    def __init__(self, env, solution: OracleSolution, fortify: bool = True, depth: int = 2):
        from camp_mujoco.planners.replica import EnvReplica

        if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
            raise ValueError(f"depth must be an int >= 1, got {depth!r}")
        self.env = env.unwrapped
        self.solution = solution
        self.depth = depth
        goal = self.env.layout.goal
        self._goal = (float(goal.x), float(goal.y))
        self.replica = EnvReplica(env)
        self.fortify = bool(fortify) and self.env.backend_name == "kinematic"
        spec = getattr(env, "spec", None)
        limit = getattr(spec, "max_episode_steps", None) if spec is not None else None
        self.max_episode_steps = int(limit) if limit else None
        self.plans: list[tuple[float, float, str]] = []
        self._plan: list[int] = []
        self._expected: list = []
        self._astar = None

    # ------------------------------------------------------------ lookahead
    def _tail(self, state) -> float:
        return self.solution.value_from_pose(state.x, state.y, state.yaw, state.serving,
                                             self._goal, self.env.step_length)

    def q_values(self, state, depth: int | None = None) -> np.ndarray:
        """(8,) exact reward of each action from a `SimState` plus the best continuation:
        ``depth - 1`` more exact decisions, then the value at the landing pose. Each level
        of the tree is one vectorised call of the task model (8, then 64 decisions)."""
        depth = self.depth if depth is None else depth
        return self._q_level([state], depth)[0]

    def _q_level(self, states: list, depth: int) -> np.ndarray:
        """(len(states), 8) lookahead values of every action from each state."""
        n = len(states)
        rewards, nxt, done = self.replica.step_many([s for s in states for _ in range(8)],
                                                    list(range(8)) * n)
        q = np.array(rewards, dtype=float)
        live = np.flatnonzero(~done)
        if live.size:
            if depth > 1:
                tail = self._q_level([nxt[i] for i in live.tolist()], depth - 1).max(axis=1)
            else:
                tail = np.array([self._tail(nxt[i]) for i in live.tolist()])
            q[live] = q[live] + tail
        return q.reshape(n, 8)

    def action_from(self, state) -> int:
        """The lookahead action from a `SimState` (the first best one on ties)."""
        return int(np.argmax(self.q_values(state)))

    # ----------------------------------------------------------- planning
    def _upper_bound(self, state) -> float:
        """No continuation from ``state`` returns more: the goal reward plus all the
        progress left (the time, signal and handover terms are <= 0)."""
        w, prm = self.env.reward_weights, self.env.reward_params
        d = math.hypot(state.x - self._goal[0], state.y - self._goal[1])
        return w.delay * (prm.goal_reward + d / self.env.step_length)

    def _rollout(self, state, choose, steps: int, beat: float = -np.inf
                 ) -> tuple[float, list[int], list]:
        """Simulate ``choose(state) -> action`` for at most ``steps`` decisions; give up
        (return -inf) once the return can no longer exceed ``beat``."""
        total, actions, states = 0.0, [], []
        for _ in range(steps):
            action = choose(state)
            reward, state, done = self.replica.step(state, action)
            total += reward
            actions.append(action)
            states.append(state)
            if done:
                break
            if total + self._upper_bound(state) < beat:
                return -np.inf, actions, states
        return total, actions, states

    def _astar_action(self, state) -> int:
        if self._astar is None:
            from camp_mujoco.planners.astar import AStarPolicy

            self._astar = AStarPolicy(self.env)
        return self._astar.action_at(state.x, state.y, state.yaw)

    def _replan(self, state) -> None:
        episode = getattr(self.env, "_episode", None) or {}
        done = len(episode.get("actions", ()))
        steps = (self.max_episode_steps - done) if self.max_episode_steps else 1000
        steps = max(int(steps), 1)
        astar = self._rollout(state, self._astar_action, steps)
        own = self._rollout(state, self.action_from, steps, beat=astar[0])
        chosen = own if own[0] >= astar[0] else astar
        self.plans.append((own[0], astar[0], "oracle" if chosen is own else "astar"))
        self._plan, self._expected = list(chosen[1]), [state] + list(chosen[2][:-1])

    @staticmethod
    def _same(a, b) -> bool:
        return (a.serving == b.serving and abs(a.x - b.x) <= 1e-9 and abs(a.y - b.y) <= 1e-9
                and abs(math.remainder(a.yaw - b.yaw, 2 * math.pi)) <= 1e-9
                and all(abs(u - v) <= 1e-9 for u, v in zip(a.timers, b.timers)))

    def __call__(self, obs) -> int:
        state = self.replica.state_of_env()
        if not self.fortify:
            return self.action_from(state)
        if not (self._plan and self._same(state, self._expected[0])):
            self._replan(state)
        self._expected.pop(0)
        return self._plan.pop(0)
