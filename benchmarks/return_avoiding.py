"""Return-avoiding greedy execution of trained agents (nothing is trained).

    python benchmarks/return_avoiding.py RUN_DIR [RUN_DIR ...]

The learners lose starts to greedy cycles: the greedy action of cell j leads into cell k and
k's leads back into j (``grid_vs_oda/discussion.md``). The return-avoiding policy is the
greedy policy with one episode's memory. It remembers where each decision of the episode
was taken and which action it took. When the robot is back within ``tol_m`` (0.5 m) of a
position where an earlier decision (not the last one) was taken, a return, the actions
taken there are excluded, and it takes the best remaining one of its cell's Q row. If
every action is excluded, it takes the greedy one. Without a return it acts exactly
greedily, so a route that never comes back to a place is unchanged.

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
        row = agent.q_table[agent._index(x)]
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


def evaluate_run(run: Path) -> dict:
    """{"scenario", "seed", "greedy", "avoiding": (success rate, mean full return)}."""
    stored = open_run(run)
    agent, env = stored.agent, make_env(stored.config)
    greedy = summarize(evaluate(greedy_policy(agent, env), env, stored.starts))
    check_reproduces(stored, greedy["mean_full_return"])
    metrics = []
    for start in stored.starts:  # one memory per episode
        metrics += evaluate(ReturnAvoidingGreedy(agent), env, [start])
    avoiding = summarize(metrics)
    return {"scenario": stored.config.env.scenario, "seed": stored.config.training.seed,
            "greedy": (greedy["success_rate"], greedy["mean_full_return"]),
            "avoiding": (avoiding["success_rate"], avoiding["mean_full_return"])}


def table(rows) -> str:
    by_scenario = defaultdict(list)
    for row in rows:
        by_scenario[row["scenario"]].append(row)
    lines = ["| scenario | runs | greedy | return-avoiding |", "|---|---|---|---|"]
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
    rows = [evaluate_run(run) for run in p.parse_args(argv).runs]
    for row in rows:
        (gs, gr), (avs, avr) = row["greedy"], row["avoiding"]
        print(f"{row['scenario']} seed {row['seed']}: greedy {gs:.2f}/{gr:.1f}, "
              f"avoiding {avs:.2f}/{avr:.1f}")
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
