"""Training throughput of the per-sample and the batched path, the ODA mini-batch update, and
whether batching changes what is learnt.

    python benchmarks/training_throughput.py [--episodes 512] [--ns 16,64,256]
        [--methods oda,grid_K121] [--oda-samples 20000] [--quality] [--quality-ns 16,64]
        [--quality-seeds 1000,1001,1002] [--quality-methods grid_K121,voda]
        [--skip-throughput] [--work-dir camp_results/training_throughput] [--out FILE.md]

One process, one thread (``OMP_NUM_THREADS=1`` etc. set before numpy is imported); every
ratio is between numbers measured in this same run. The 1-minute load average before and
after goes into the result file (the development machine is shared).

1. **Training decisions/s** on ``thesis`` with the shipped configs (``oda``: Q-ODA;
   ``grid_K121``: the 11 x 11 grid; the benchmark's overrides), ``--episodes`` training
   episodes, no evaluation or checkpoint inside the timed loop: ``training.train`` (today's
   single-env loop) against ``batched_training.train_batched`` at each N of ``--ns``. The
   per-sample run is timed before and after the batched ones and the mean is the baseline.
   The decision table of the kinematic model is filled before any timing (a one-off per
   process). decisions/s = training decisions / time in the training loop (the batched
   loop's time includes the tail in which robots without an episode idle).
2. **ODA update per sample** at K = 128 codevectors, d = 4 (recorded CartPole states,
   standardised, as ``oda_peer_check.py``), K fixed (no splitting): ``update`` (batch form)
   per sample, ``update_batch`` on batches of B states (time / B), and the reference
   package's ``sa_step`` per sample when ``online-deterministic-annealing`` is importable.
3. **Quality** (``--quality``): greedy success and mean full return on ``thesis`` for
   ``grid_K121`` (400 episodes) and ``voda`` (500 episodes), tuning seeds (default 1000-1002) with
   evaluation starts seed 777 (never the reported seeds 0-9 / starts 12345), per-sample
   against batched at each N of ``--quality-ns``. Runs are stored under ``--work-dir`` and
   resumed.
"""

from __future__ import annotations

import argparse
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
import dataclasses  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym  # noqa: E402

import camp_mujoco  # noqa: E402,F401  (registers the envs)
from camp_mujoco.agents import ODAQuantizer  # noqa: E402
from camp_mujoco.experiments.batched_training import train_batched  # noqa: E402
from camp_mujoco.experiments.benchmark import build_specs  # noqa: E402
from camp_mujoco.experiments.sweep import learner_config  # noqa: E402
from camp_mujoco.experiments.training import train  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402

from camp_mujoco.experiments.provenance import machine_line  # noqa: E402

SCENARIO = "thesis"
QUALITY = (("grid_K121", 400), ("voda", 500))
QUALITY_SEEDS = (1000, 1001, 1002)
QUALITY_EVAL_SEED = 777


def warm_up() -> None:
    """Fill the kinematic decision table (module cache, shared by every env of the process)."""
    env = gym.make("camp_mujoco/CampNav-v0", scenario=SCENARIO)
    env.unwrapped.backend.warm_up(env.unwrapped.step_length)
    env.unwrapped.model.table.warm_up()
    env.close()


def run_config(method: str, episodes: int, seed: int = 0, extra=()):
    """The benchmark's config of ``method`` on ``thesis`` (its own overrides), ``episodes``."""
    spec = build_specs([SCENARIO], [method], 1, episodes, 10, False, list(extra))[0]
    return learner_config(dataclasses.replace(spec, seed=seed))


def throughput(method: str, episodes: int, ns, work: Path) -> dict:
    """Decisions/s of the per-sample loop (before and after) and the batched one per N."""
    timing = ["training.eval_every=0", "training.checkpoint_every=0", "training.eval_starts=1"]
    config = run_config(method, episodes, extra=timing)
    out = {}

    def single(tag):
        final = train(config, work / f"{method}_single_{tag}", resume=False, progress=False)
        return final["decisions_per_s"], final["train_decisions"]

    out["single_before"] = single("before")
    print(method, "single", out["single_before"], flush=True)
    for n in ns:
        final = train_batched(config, work / f"{method}_batched_{n}", n, resume=False, progress=False)
        out[n] = (final["decisions_per_s"], final["train_decisions"])
        print(method, "batched", n, out[n], flush=True)
    out["single_after"] = single("after")
    print(method, "single", out["single_after"], flush=True)
    return out


# ----------------------------------------------------------------------------- ODA update
def fixed_k_oda(x: np.ndarray, K: int, rng) -> ODAQuantizer:
    """An ODA quantizer with K codevectors at data points, mid-level at T = 1, that never
    ends its level (the per-sample time at fixed K, as oda_peer_check.py measures it)."""
    q = ODAQuantizer(x.shape[1], K_max=K, T_max=1.0, T_min=1e-3, conv_count=10**9)
    q.set_state({**q.get_state(), "mu": x[rng.choice(len(x), K, replace=False)].copy(),
                 "rho": np.full(K, 1.0 / K), "sigma": np.zeros((K, x.shape[1])),
                 "perturbed": np.array(True), "initialized": np.array(True)})
    q.sigma = q.mu * q.rho[:, None]
    return q


def oda_update_times(x: np.ndarray, K: int, samples: int, batches, repeats: int = 3) -> dict:
    """Seconds per sample: per-sample ``update``, ``update_batch`` at each B, the reference."""
    rng = np.random.default_rng(0)
    res = {}
    best = np.inf
    n = min(samples, 4000)
    for _ in range(repeats):
        q = fixed_k_oda(x, K, rng)
        t0 = time.perf_counter()
        for i in range(n):
            q.update(x[i % len(x)])
        best = min(best, (time.perf_counter() - t0) / n)
    res["update"] = best
    for B in batches:
        best = np.inf
        n_batches = max(1, samples // B)
        for _ in range(repeats):
            q = fixed_k_oda(x, K, rng)
            t0 = time.perf_counter()
            for j in range(n_batches):
                q.update_batch(x[(np.arange(B) + j * B) % len(x)])
            best = min(best, (time.perf_counter() - t0) / (n_batches * B))
        res[f"update_batch B={B}"] = best
    try:
        from oda_peer_check import per_sample_time_ref
        res["reference sa_step"] = per_sample_time_ref(x, K, max(20, int(4000 / K)), repeats, rng)
    except ImportError as exc:
        res["reference sa_step"] = f"not importable ({exc})"
    return res


# ----------------------------------------------------------------------------- quality
def quality(ns, work: Path, seeds=QUALITY_SEEDS, methods=None) -> list[dict]:
    rows = []
    for method, episodes in QUALITY:
        if methods is not None and method not in methods:
            continue
        for seed in seeds:
            config = run_config(method, episodes, seed, [f"training.eval_seed={QUALITY_EVAL_SEED}"])
            for n in (None, *ns):
                path = work / "quality" / ("per_sample" if n is None else f"batched_{n}") / f"{method}__seed{seed}"
                final = (train(config, path, resume=True, progress=False) if n is None else
                         train_batched(config, path, n, resume=True, progress=False))
                rows.append({"method": method, "seed": seed, "n": n, "episodes": final["episodes"],
                             "K": final["K"], "success": final["summary"]["success_rate"],
                             "return": final["summary"]["mean_full_return"],
                             "decisions": final["train_decisions"]})
                print(rows[-1], flush=True)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=512, help="training episodes per timed run")
    p.add_argument("--ns", default="16,64,256", help="robots of the batched runs")
    p.add_argument("--methods", default="oda,grid_K121")
    p.add_argument("--oda-samples", type=int, default=20000, help="samples per update_batch timing")
    p.add_argument("--oda-batches", default="64,256,512")
    p.add_argument("--quality", action="store_true", help="also the quality comparison (slow)")
    p.add_argument("--quality-ns", default="16,64")
    p.add_argument("--quality-seeds", default=",".join(map(str, QUALITY_SEEDS)),
                   help="tuning seeds of the quality runs (never 0-9, the reported ones)")
    p.add_argument("--quality-methods", default=",".join(m for m, _ in QUALITY))
    p.add_argument("--skip-throughput", action="store_true", help="only the ODA timing and --quality")
    p.add_argument("--work-dir", type=Path, default=Path("camp_results/training_throughput"))
    p.add_argument("--out", type=Path,
                   default=Path(__file__).resolve().parent / "results" / "training_throughput.md")
    args = p.parse_args(argv)
    argv_list = sys.argv[1:] if argv is None else list(argv)
    command = "python benchmarks/training_throughput.py " + " ".join(shlex.quote(a) for a in argv_list)
    ns = [int(v) for v in args.ns.split(",")]
    load_before = os.getloadavg()[0]
    t_start = time.perf_counter()
    warm_up()
    lines = ["# Training throughput: per-sample vs batched, and the ODA mini-batch update", "",
             f"Command: `{command.strip()}`", ""]

    if not args.skip_throughput:
        lines += [f"## Training decisions/s (`{SCENARIO}`, {args.episodes} episodes per run)", "",
                  "Per-sample: `training.train` (today's single-env loop), timed before and after "
                  "the batched runs; baseline = their mean. Batched: `train_batched` on the native "
                  "vector env. decisions/s = training decisions / time in the training loop.", "",
                  "| method | path | N | training decisions | decisions/s | / per-sample |",
                  "|---|---|---|---|---|---|"]
        for method in args.methods.split(","):
            res = throughput(method, args.episodes, ns, args.work_dir / "timing")
            base = 0.5 * (res["single_before"][0] + res["single_after"][0])
            for tag in ("single_before", "single_after"):
                rate, dec = res[tag]
                lines.append(f"| {method} | per-sample ({tag.split('_')[1]}) | 1 | {dec} | {rate:.0f} | "
                             f"{rate / base:.2f}x |")
            for n in ns:
                rate, dec = res[n]
                lines.append(f"| {method} | batched | {n} | {dec} | {rate:.0f} | {rate / base:.1f}x |")
        lines.append("")

    from oda_peer_check import cartpole_states
    x = cartpole_states()
    batches = [int(v) for v in args.oda_batches.split(",")]
    times = oda_update_times(x, 128, args.oda_samples, batches)
    ref = times.get("reference sa_step")
    lines += ["## ODA update per sample (K = 128, d = 4, CartPole states, K fixed)", "",
              "| update | us per sample | / per-sample update | reference / this |",
              "|---|---|---|---|"]
    for name, t in times.items():
        if isinstance(t, str):
            lines.append(f"| {name} | {t} | | |")
            continue
        vs_ref = f"{ref / t:.0f}x" if isinstance(ref, float) else "n/a"
        lines.append(f"| {name} | {t * 1e6:.2f} | {times['update'] / t:.1f}x | {vs_ref} |")
    lines.append("")

    if args.quality:
        qns = [int(v) for v in args.quality_ns.split(",")]
        qseeds = [int(v) for v in args.quality_seeds.split(",")]
        if any(0 <= s_ <= 9 for s_ in qseeds):
            p.error("--quality-seeds: seeds 0-9 are the reported ones; use tuning seeds")
        qmethods = args.quality_methods.split(",")
        rows = quality(qns, args.work_dir, qseeds, qmethods)
        lines += [f"## Quality on `{SCENARIO}` (tuning seeds {', '.join(map(str, qseeds))}, "
                  f"evaluation starts seed {QUALITY_EVAL_SEED}, 10 starts)", "",
                  "Greedy success rate and mean full return after training; per-sample = "
                  "`camp train`, batched N = `camp train --batched N`, same config and seeds.", "",
                  "| method | path | " + " | ".join(f"seed {s}" for s in qseeds)
                  + " | mean success | mean return | final K |", "|---|---|" + "---|" * (len(qseeds) + 3)]
        for method in qmethods:
            for n in (None, *qns):
                sel = [r for r in rows if r["method"] == method and r["n"] == n]
                cells = [f"{r['success']:.1f} ({r['return']:.0f})" for r in sel]
                lines.append(f"| {method} | {'per-sample' if n is None else f'batched {n}'} | "
                             + " | ".join(cells)
                             + f" | {np.mean([r['success'] for r in sel]):.2f} | "
                             f"{np.mean([r['return'] for r in sel]):.0f} | "
                             f"{', '.join(str(r['K']) for r in sel)} |")
        lines.append("")

    load_after = os.getloadavg()[0]
    lines[4:4] = [f"Machine: {machine_line()}; one process, one thread; 1-minute load average "
                  f"{load_before:.2f} before and {load_after:.2f} after the run "
                  f"({time.perf_counter() - t_start:.0f} s).", ""]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
