"""The optimal policy of a trained agent's aggregated MDP, planned on a sampled model.

    python benchmarks/aggregate_planning.py RUN_DIR [RUN_DIR ...] [--per-cell 40] [--seed 0]

A hybrid Q-learner's values are those of an aggregated MDP whose cells are its partition
and whose transitions are weighted by where the agent itself goes inside each cell.
This script asks what the same partition gives when the model is planned instead:

1. sample free positions uniformly over the hall (4 x K x ``--per-cell`` of them),
   assign them to the agent's cells and keep up to ``--per-cell`` per cell (a cell too
   small to receive any stays unsampled); uniform yaw;
2. from each, step every action once in the run's env and count the next cell, the
   reward and whether the episode terminated: P(k' | k, a), R(k, a);
3. run value iteration (the agent's gamma) on that model; pairs never sampled get -inf;
4. score the greedy policy of the planned Q* and the agent's own greedy policy from the
   run's evaluation starts (single env, full reward).

If planning on the partition were enough, a certainty-equivalence learner (Dyna on the
aggregate) would only need the model. If the planned policy is far worse than the
learnt one, the learnt values depend on the agent's own visit distribution inside each
cell (the aggregate is not Markov), and a model has to be weighted the same way.

Each RUN_DIR is a ``camp train`` output. The agent's greedy score must reproduce the run's
stored final mean return (`camp_mujoco.experiments.stored_run.check_reproduces`). Prints
one line per run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import camp_mujoco  # noqa: E402,F401  (registers the envs)
from camp_mujoco.experiments.evaluation import evaluate, summarize  # noqa: E402
from camp_mujoco.experiments.stored_run import check_reproduces, open_run  # noqa: E402
from camp_mujoco.experiments.training import greedy_policy, make_env  # noqa: E402
from camp_mujoco.world.layout import Rect  # noqa: E402


def sampled_model(agent, env, per_cell: int, rng: np.random.Generator):
    """(P (K, n, K), R (K, n), sampled (K, n) bool) of the aggregated MDP (module docstring);
    P's rows sum to 1 - P(terminal | k, a)."""
    layout = env.unwrapped.layout
    K, n = agent.q_table.shape
    positions = layout.sample_free(rng, 4 * K * per_cell,
                                   region=Rect(0.0, 0.0, layout.width, layout.depth))
    cells = agent.cells_of(positions)
    P, R, count = np.zeros((K, n, K)), np.zeros((K, n)), np.zeros((K, n))
    for k in range(K):
        for x, y in positions[cells == k][:per_cell]:
            yaw = float(rng.uniform(-np.pi, np.pi))
            for a in range(n):
                env.reset(options={"start": (float(x), float(y), yaw)})
                obs, reward, terminated, _, _ = env.step(a + agent.action_start)
                count[k, a] += 1
                R[k, a] += reward
                if not terminated:
                    P[k, a, agent.cells_of(np.asarray(obs, dtype=float)[None])[0]] += 1
    sampled = count > 0
    R[sampled] /= count[sampled]
    P[sampled] /= count[sampled][:, None]
    return P, R, sampled


def value_iteration(P, R, gamma: float, tol: float = 1e-9, max_iter: int = 100_000):
    """Q* (K, n) of the model: Q = R + gamma P max_a' Q, iterated to a sup-norm change < tol."""
    Q = np.zeros_like(R)
    for _ in range(max_iter):
        new = R + gamma * P @ Q.max(axis=1)
        if np.abs(new - Q).max() < tol:
            return new
        Q = new
    return Q


def plan_run(run: Path, per_cell: int = 40, seed: int = 0) -> dict:
    """{"scenario", "seed", "agent", "planned": (success, mean full return), "agreement"}."""
    stored = open_run(run)
    agent, env = stored.agent, make_env(stored.config)
    own = summarize(evaluate(greedy_policy(agent, env), env, stored.starts))
    check_reproduces(stored, own["mean_full_return"])
    P, R, sampled = sampled_model(agent, env, per_cell, np.random.default_rng(seed))
    planned_q = np.where(sampled, value_iteration(P, R, agent.gamma), -np.inf)
    learnt_q = agent.q_table
    agent.q_table = planned_q
    try:
        planned = summarize(evaluate(greedy_policy(agent, env), env, stored.starts))
    finally:
        agent.q_table = learnt_q
    agreement = float((planned_q.argmax(axis=1) == learnt_q.argmax(axis=1)).mean())
    return {"scenario": stored.config.env.scenario, "seed": stored.config.training.seed,
            "agent": (own["success_rate"], own["mean_full_return"]),
            "planned": (planned["success_rate"], planned["mean_full_return"]),
            "agreement": agreement}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR")
    p.add_argument("--per-cell", type=int, default=40, help="sampled positions per cell")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampled positions")
    args = p.parse_args(argv)
    if args.per_cell < 1:
        p.error(f"--per-cell must be >= 1, got {args.per_cell}")
    for run in args.runs:
        row = plan_run(run, args.per_cell, args.seed)
        (s0, r0), (s1, r1) = row["agent"], row["planned"]
        print(f"{row['scenario']} seed {row['seed']}: learnt {s0:.2f}/{r0:.1f}, planned "
              f"{s1:.2f}/{r1:.1f}, same greedy action in {row['agreement']:.2f} of the cells",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
