"""Soft-greedy policy extraction on trained agents (nothing is trained).

    python benchmarks/soft_greedy.py RUN_DIR [RUN_DIR ...] [--temperatures 0,0.25,0.5,1,2]
        [--out FILE.md]

A hybrid Q-learner acts greedily on the Q row of the one cell its state falls in. The soft
greedy policy at temperature T [feature units^2, m^2 for positions] instead acts on a
Gibbs-weighted blend of every row, the association ODA itself uses at temperature T::

    a(x) = argmax_a sum_j w_j(x) Q[j, a],   w_j(x) = exp(-||x - mu_j||^2 / T) / Z(x)

with mu_j the codevectors (a grid's cell centres); T = 0 is the hard greedy policy. The
question it answers: do the greedy cycles on Voronoi boundaries (``grid_vs_oda/discussion.md``)
go away when the policy reads the neighbouring cells' values near a boundary?

Each RUN_DIR is a ``camp train`` output (``agent.npz`` with its training state,
``final_eval.json``); every policy is scored on the run's own evaluation starts (those the
training state records) with the full reward
(`evaluation.evaluate_vector`). T = 0 must reproduce the run's stored final mean return
exactly, or the script stops (another env, scenario or code than the run's). Prints, per
scenario and T, the mean over runs of the mean full return and of the success rate.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import camp_mujoco  # noqa: E402,F401  (registers the envs)
from camp_mujoco.agents import HybridQAgent  # noqa: E402
from camp_mujoco.agents.hybrid_q import gibbs_weights  # noqa: E402
from camp_mujoco.experiments.evaluation import evaluate_vector, summarize  # noqa: E402
from camp_mujoco.experiments.stored_run import check_reproduces, open_run  # noqa: E402
from camp_mujoco.experiments.training import greedy_rows, open_vector_env  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402


def soft_greedy(agent: HybridQAgent, temperature: float):
    """The batched policy obs (m, d) -> actions (m,) at ``temperature`` (module docstring);
    0: the agent's own greedy action, row by row (`training.greedy_rows`)."""
    if temperature == 0.0:
        return greedy_rows(agent)
    mu = np.asarray(agent.quantizer.codevectors, dtype=float)

    def policy(obs):
        w = gibbs_weights(agent._features(np.asarray(obs, dtype=float)), mu, temperature)
        return np.argmax(w @ agent.q_table, axis=1) + agent.action_start

    return policy


def evaluate_run(run: Path, temperatures) -> dict:
    """{"scenario", "seed", "K", T: (success rate, mean full return)} for one run."""
    stored = open_run(run)
    agent = stored.agent
    vec = open_vector_env(stored.config, len(stored.starts))
    row = {"scenario": stored.config.env.scenario, "seed": stored.config.training.seed,
           "K": agent.quantizer.K}
    for t in temperatures:
        summary = summarize(evaluate_vector(soft_greedy(agent, t), vec, stored.starts))
        row[t] = (summary["success_rate"], summary["mean_full_return"])
    if 0.0 in row:
        check_reproduces(stored, row[0.0][1])
    return row


def table(rows, temperatures) -> str:
    by_scenario = defaultdict(list)
    for row in rows:
        by_scenario[row["scenario"]].append(row)
    head = " | ".join(f"T = {t:g}" for t in temperatures)
    lines = [f"| scenario | runs | {head} |", "|---|---|" + "---|" * len(temperatures)]
    means = defaultdict(list)
    for scenario, group in sorted(by_scenario.items()):
        cells = []
        for t in temperatures:
            ret = float(np.mean([r[t][1] for r in group]))
            means[t].append(ret)
            cells.append(f"{ret:.1f} ({np.mean([r[t][0] for r in group]):.2f})")
        lines.append(f"| {scenario} | {len(group)} | " + " | ".join(cells) + " |")
    lines.append(f"| mean over scenarios | {len(rows)} | "
                 + " | ".join(f"{np.mean(means[t]):.1f}" for t in temperatures) + " |")
    return ("Mean full return over runs (mean success rate), greedy on each run's evaluation "
            "starts; T = 0 is the hard greedy policy.\n\n" + "\n".join(lines) + "\n")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    p.add_argument("--temperatures", default="0,0.25,0.5,1,2",
                   help="comma-separated T >= 0 [feature units^2] (default %(default)s)")
    p.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = p.parse_args(argv)
    temperatures = [float(t) for t in args.temperatures.split(",")]
    if any(not np.isfinite(t) or t < 0 for t in temperatures):
        p.error(f"--temperatures must be finite and >= 0, got {args.temperatures}")
    rows = []
    for run in args.runs:
        rows.append(evaluate_run(run, temperatures))
        print(run, " ".join(f"{t:g}:{rows[-1][t][1]:.1f}" for t in temperatures), flush=True)
    text = table(rows, temperatures)
    print(text)
    if args.out is not None:
        atomic_write_text(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
