"""Return-avoiding greedy execution of trained agents (nothing is trained), and greedy
execution with inertia.

    python benchmarks/return_avoiding.py RUN_DIR [RUN_DIR ...]
    python benchmarks/return_avoiding.py --policy inertia --delta 1.0 RUN_DIR [RUN_DIR ...]

The learners lose starts to greedy cycles: the greedy action of cell j leads into cell k and
k's leads back into j (``grid_vs_oda/discussion.md``). The return-avoiding policy is the
greedy policy with one episode's memory. It remembers where each decision of the episode
was taken and which action it took. When the robot is back within ``tol_m`` (0.5 m) of a
position where an earlier decision (not the last one) was taken, a return, the actions
taken there are excluded, and it takes the best remaining one of its cell's Q row. If
every action is excluded, it takes the greedy one. Without a return it acts exactly
greedily, so a route that never comes back to a place is unchanged.

The inertia policy (``--policy inertia``) keeps the previous decision's action while its
value in the current cell's row is within ``delta`` (reward units) of the row's maximum,
and otherwise acts greedily. A cycle needs at least two different actions (its moves add
up to no displacement), and the cycles examined in ``grid_vs_oda_2000ep/tuning.md``
(session 14) sit in rows whose values are within a few units of each other; inertia asks
whether holding a near-best heading carries the robot through them. Both policies read
the table the greedy policy reads (``policy_table``: Q, or Qbar with ``q_average``).

It uses only what the agent has: its Q-table, its quantizer, and its own trajectory in the
episode. The question it answers: are the lost starts cycles that a planner with a memory
of one episode would avoid, and what does avoiding them cost elsewhere?

Each RUN_DIR is a ``camp train`` output (``agent.npz`` with its training state,
``final_eval.json``). Both policies are scored in the single env on the run's own
evaluation starts with the full reward. The greedy column must reproduce the run's stored
final mean return (`camp_mujoco.experiments.stored_run.check_reproduces`).
Prints, per scenario, the mean over runs of the mean full return and of the success rate.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import camp_mujoco  # noqa: E402,F401  (registers the envs)
from camp_mujoco.agents import HybridQAgent  # noqa: E402
from camp_mujoco.experiments.evaluation import evaluate, summarize  # noqa: E402
from camp_mujoco.experiments.stored_run import check_reproduces, open_run  # noqa: E402
from camp_mujoco.experiments.training import greedy_policy, make_env  # noqa: E402


class ReturnAvoidingGreedy:
    """The policy of the module docstring for one episode: call it on each observation."""

    def __init__(self, agent: HybridQAgent, tol_m: float = 0.5):
        self.agent = agent
        self.tol2 = tol_m ** 2
        self.positions: list[np.ndarray] = []   # where each earlier decision was taken
        self.actions: list[int] = []             # and which action it took

    def __call__(self, obs) -> int:
        agent = self.agent
        x = agent._check_obs(obs)
        row = agent.policy_table[agent._index(x)]
        banned = set()
        if len(self.positions) >= 2:             # the last decision's start is not a return
            earlier = np.asarray(self.positions[:-1])
            near = ((earlier[:, :2] - x[:2]) ** 2).sum(axis=1) <= self.tol2
            banned = {self.actions[i] for i in np.flatnonzero(near)}
        if banned and len(banned) < row.size:    # a return: the best action not taken here
            allowed = row.copy()
            allowed[list(banned)] = -np.inf
            a = int(np.argmax(allowed))
        else:
            a = int(np.argmax(row))
        self.positions.append(x)
        self.actions.append(a)
        return a + agent.action_start


class InertiaGreedy:
    """The inertia policy of the module docstring for one episode: the previous action
    while it is within ``delta`` of the best value of the current row, else the greedy one."""

    def __init__(self, agent: HybridQAgent, delta: float = 1.0):
        if not delta >= 0.0:
            raise ValueError(f"delta must be >= 0, got {delta!r}")
        self.agent, self.delta = agent, float(delta)
        self.previous: int | None = None

    def __call__(self, obs) -> int:
        agent = self.agent
        row = agent.policy_table[agent._index(agent._check_obs(obs))]
        a = int(np.argmax(row))
        if self.previous is not None and row[self.previous] >= row[a] - self.delta:
            a = self.previous
        self.previous = a
        return a + agent.action_start


def memory_policy(agent: HybridQAgent, policy: str, delta: float):
    """A fresh one-episode policy: ``"avoiding"`` or ``"inertia"``."""
    return ReturnAvoidingGreedy(agent) if policy == "avoiding" else InertiaGreedy(agent, delta)


def evaluate_run(run: Path, policy: str = "avoiding", delta: float = 1.0) -> dict:
    """{"scenario", "seed", "greedy", "avoiding": (success rate, mean full return)}; the
    "avoiding" entry is the chosen memory policy's (``policy``)."""
    stored = open_run(run)
    agent, env = stored.agent, make_env(stored.config)
    greedy = summarize(evaluate(greedy_policy(agent, env), env, stored.starts))
    check_reproduces(stored, greedy["mean_full_return"])
    metrics = []
    for start in stored.starts:  # one memory per episode
        metrics += evaluate(memory_policy(agent, policy, delta), env, [start])
    avoiding = summarize(metrics)
    return {"scenario": stored.config.env.scenario, "seed": stored.config.training.seed,
            "greedy": (greedy["success_rate"], greedy["mean_full_return"]),
            "avoiding": (avoiding["success_rate"], avoiding["mean_full_return"])}


def table(rows, label: str = "return-avoiding") -> str:
    by_scenario = defaultdict(list)
    for row in rows:
        by_scenario[row["scenario"]].append(row)
    lines = [f"| scenario | runs | greedy | {label} |", "|---|---|---|---|"]
    means = defaultdict(list)
    for scenario, group in sorted(by_scenario.items()):
        cells = []
        for policy in ("greedy", "avoiding"):
            ret = float(np.mean([r[policy][1] for r in group]))
            means[policy].append(ret)
            cells.append(f"{ret:.1f} ({np.mean([r[policy][0] for r in group]):.2f})")
        lines.append(f"| {scenario} | {len(group)} | " + " | ".join(cells) + " |")
    lines.append(f"| mean over scenarios | {len(rows)} | {np.mean(means['greedy']):.1f} | "
                 f"{np.mean(means['avoiding']):.1f} |")
    return ("Mean full return over runs (mean success rate) on each run's evaluation starts.\n\n"
            + "\n".join(lines) + "\n")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    p.add_argument("--policy", choices=("avoiding", "inertia"), default="avoiding")
    p.add_argument("--delta", type=float, default=1.0,
                   help="inertia: largest value loss that keeps the previous action [reward]")
    args = p.parse_args(argv)
    if not args.delta >= 0.0:
        p.error(f"--delta must be >= 0, got {args.delta}")
    rows = [evaluate_run(run, args.policy, args.delta) for run in args.runs]
    for row in rows:
        (gs, gr), (avs, avr) = row["greedy"], row["avoiding"]
        print(f"{row['scenario']} seed {row['seed']}: greedy {gs:.2f}/{gr:.1f}, "
              f"{args.policy} {avs:.2f}/{avr:.1f}")
    label = "return-avoiding" if args.policy == "avoiding" else f"inertia (delta {args.delta:g})"
    print(table(rows, label))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
