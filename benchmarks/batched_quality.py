"""Does batched training learn what per-sample training learns? Tuning seeds only.

    python benchmarks/batched_quality.py [--methods grid_K121,voda] [--scenarios thesis,dense_aisles]
        [--ns 1,16,64] [--seeds 1000,1001,1002,1003] [--episodes 500] [--eval-seed 777]
        [--sequential-updates] [--work-dir camp_results/batched_quality]
        [--out benchmarks/results/batched_quality/quality.md]

For every method (a `camp benchmark` learner: its shipped config with the benchmark's
overrides), scenario, seed and N: ``training.train`` (N = 1, the per-sample path) or
``batched_training.train_batched`` with N robots (N > 1), ``--episodes`` training episodes,
then the greedy evaluation on 10 fixed starts drawn with ``--eval-seed``. Seeds 0-9 and
evaluation seed 12345 are the reported ones and are refused. One process, one thread; runs
are stored under ``--work-dir`` and resumed (a finished run is only read back).

``--sequential-updates`` (a diagnostic, for learners whose quantizer does not move,
``agent.vq_every = 0``): the batched loop's ``learn_batch`` is replaced by the per-sample
``observe`` applied to the N transitions one by one in robot order, each with the learning
rate of its own episode (a Gauss-Seidel sweep: every target reads the table as updated by
the rows before it). Batched runs with it isolate the effect of interleaving N episodes
from that of the batched update rule.

Output (``--out`` and the same name with ``.csv``): per run the greedy success rate and
mean full return; per (method, scenario, N) the mean success, the IQM over seeds of the
mean full return with its 95 % percentile-bootstrap CI, and the IQM difference to N = 1
with its CI (`camp_mujoco.experiments.metrics`).
"""

from __future__ import annotations

import argparse
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
import csv  # noqa: E402
import dataclasses  # noqa: E402
import io  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from camp_mujoco.agents import HybridQAgent  # noqa: E402
from camp_mujoco.experiments.batched_training import train_batched  # noqa: E402
from camp_mujoco.experiments.benchmark import build_specs  # noqa: E402
from camp_mujoco.experiments.metrics import iqm_ci, iqm_difference_ci  # noqa: E402
from camp_mujoco.experiments.provenance import machine_line  # noqa: E402
from camp_mujoco.experiments.sweep import learner_config  # noqa: E402
from camp_mujoco.experiments.training import train  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402


REPORTED_SEEDS = range(0, 10)
REPORTED_EVAL_SEED = 12345
FIELDS = ("method", "scenario", "seed", "n", "episodes", "success", "return", "K", "decisions",
          "train_wall_s")


def sequential_learn_batch(agent: HybridQAgent, obs, action, reward, next_obs, terminated,
                           episode=None) -> np.ndarray:
    """``learn_batch`` as N per-sample ``observe`` calls in row order (see the module
    docstring); returns the TD errors (N,). Only for ``agent.vq_every == 0``."""
    if agent.vq_every or agent.replay is not None or agent._value_aware:
        raise ValueError("--sequential-updates is for learners with a fixed quantizer, no "
                         "replay and no value-aware quantizer (agent.vq_every = 0)")
    alphas = agent.schedules(episode)[1] if episode is not None else np.full(len(action), agent.alpha)
    keep, td = agent.alpha, np.empty(len(action))
    for i in range(len(action)):
        agent.alpha = float(alphas[i])
        td[i] = agent.observe(obs[i], int(action[i]), float(reward[i]), next_obs[i],
                              bool(terminated[i]))
    agent.alpha = keep
    return td


def run(method: str, scenario: str, seed: int, n: int, episodes: int, eval_seed: int,
        work: Path, sequential: bool) -> dict:
    spec = build_specs([scenario], [method], 1, episodes, 10, False,
                       [f"training.eval_seed={eval_seed}"])[0]
    config = learner_config(dataclasses.replace(spec, seed=seed))
    tag = "sequential" if sequential and n > 1 else "standard"
    path = work / tag / f"{method}__{scenario}__ep{episodes}__n{n}__seed{seed}"
    if n == 1:
        final = train(config, path, resume=True, progress=False)
    else:
        final = train_batched(config, path, n, resume=True, progress=False)
    return {"method": method, "scenario": scenario, "seed": seed, "n": n,
            "episodes": final["episodes"], "success": final["summary"]["success_rate"],
            "return": final["summary"]["mean_full_return"], "K": final["K"],
            "decisions": final["train_decisions"], "train_wall_s": final["train_wall_s"]}


def summary_rows(rows: list[dict]) -> list[dict]:
    """Per (method, scenario, n): mean success, IQM return [CI], IQM difference to n = 1."""
    out = []
    keys = sorted({(r["method"], r["scenario"], r["n"]) for r in rows},
                  key=lambda k: (k[0], k[1], k[2]))
    for method, scenario, n in keys:
        sel = [r for r in rows if (r["method"], r["scenario"], r["n"]) == (method, scenario, n)]
        ret = np.array([r["return"] for r in sel])
        point, low, high = iqm_ci(ret)
        base = np.array([r["return"] for r in rows
                         if (r["method"], r["scenario"], r["n"]) == (method, scenario, 1)])
        diff = iqm_difference_ci(ret, base) if n != 1 and base.size else (np.nan,) * 3
        out.append({"method": method, "scenario": scenario, "n": n, "seeds": len(sel),
                    "success": float(np.mean([r["success"] for r in sel])),
                    "iqm_return": point, "ci": (low, high), "diff": diff,
                    "decisions": float(np.mean([r["decisions"] for r in sel]))})
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--methods", default="grid_K121,voda")
    p.add_argument("--scenarios", default="thesis,dense_aisles")
    p.add_argument("--ns", default="1,16,64", help="robots per run; 1 = the per-sample path")
    p.add_argument("--seeds", default="1000,1001,1002,1003")
    p.add_argument("--episodes", type=int, default=500)
    p.add_argument("--eval-seed", type=int, default=777)
    p.add_argument("--sequential-updates", action="store_true",
                   help="diagnostic: batched runs update one transition at a time")
    p.add_argument("--work-dir", type=Path, default=Path("camp_results/batched_quality"))
    p.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results"
                   / "batched_quality" / "quality.md")
    args = p.parse_args(argv)
    seeds = [int(v) for v in args.seeds.split(",")]
    ns = [int(v) for v in args.ns.split(",")]
    if any(s in REPORTED_SEEDS for s in seeds) or args.eval_seed == REPORTED_EVAL_SEED:
        p.error("seeds 0-9 and --eval-seed 12345 are the reported ones; use tuning seeds")
    if any(n < 1 for n in ns) or args.episodes < 1:
        p.error("--ns and --episodes must be >= 1")
    argv_list = sys.argv[1:] if argv is None else list(argv)
    command = "python benchmarks/batched_quality.py " + " ".join(shlex.quote(a) for a in argv_list)
    if args.sequential_updates:
        HybridQAgent.learn_batch = sequential_learn_batch
    load_before, t0 = os.getloadavg()[0], time.perf_counter()
    rows = []
    for method in args.methods.split(","):
        for scenario in args.scenarios.split(","):
            for seed in seeds:
                for n in ns:
                    rows.append(run(method, scenario, seed, n, args.episodes, args.eval_seed,
                                    args.work_dir, args.sequential_updates))
                    print(rows[-1], flush=True)
    load_after = os.getloadavg()[0]

    lines = [f"# Batched vs per-sample training quality ({args.episodes} episodes)", "",
             f"Command: `{command.strip()}`", "",
             f"Machine: {machine_line()}; one process, one thread; 1-minute load average "
             f"{load_before:.2f} before and {load_after:.2f} after ({time.perf_counter() - t0:.0f} s, "
             "finished runs read back, not retrained).", "",
             f"Tuning seeds {', '.join(map(str, seeds))}; 10 evaluation starts from seed "
             f"{args.eval_seed}; greedy success rate and mean full return per run. N = 1 is the "
             "per-sample path (`camp train`), N > 1 `camp train --batched N`"
             + (" with per-transition sequential updates (`--sequential-updates`)"
                if args.sequential_updates else "") + ".", "",
             "| method | scenario | N | seeds | mean success | IQM return [95 % CI] | "
             "IQM diff to N = 1 [95 % CI] | mean training decisions |",
             "|---|---|---|---|---|---|---|---|"]
    for s in summary_rows(rows):
        d = s["diff"]
        diff = "" if np.isnan(d[0]) else f"{d[0]:+.1f} [{d[1]:+.1f}, {d[2]:+.1f}]"
        lines.append(f"| {s['method']} | {s['scenario']} | {s['n']} | {s['seeds']} | "
                     f"{s['success']:.2f} | {s['iqm_return']:.1f} [{s['ci'][0]:.1f}, "
                     f"{s['ci'][1]:.1f}] | {diff} | {s['decisions']:.0f} |")
    lines += ["", "Per run: success (mean full return).", "",
              "| method | scenario | N | " + " | ".join(f"seed {s}" for s in seeds) + " |",
              "|---|---|---|" + "---|" * len(seeds)]
    for method in args.methods.split(","):
        for scenario in args.scenarios.split(","):
            for n in ns:
                sel = {r["seed"]: r for r in rows
                       if (r["method"], r["scenario"], r["n"]) == (method, scenario, n)}
                lines.append(f"| {method} | {scenario} | {n} | " + " | ".join(
                    f"{sel[s]['success']:.1f} ({sel[s]['return']:.0f})" for s in seeds) + " |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, "\n".join(lines) + "\n")
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(args.out.with_suffix(".csv"), buf.getvalue())
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
