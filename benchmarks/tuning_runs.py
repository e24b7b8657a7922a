"""Run, and summarise, the tuning-seed runs of the Q-ODA candidates in
``benchmarks/results/grid_vs_oda_2000ep/tuning.md``.

Every candidate is ``camp train --config voda`` at the thesis's budget (2000 episodes, per
sample) on a tuning seed with the tuning evaluation starts (``training.eval_seed = 777``),
plus the candidate's ``--set`` overrides (``CANDIDATES``; `k121` is the bar; a candidate of
``CANDIDATE_CONFIGS`` trains with that config instead of voda's). Nothing
here touches the reported seeds (0-29: the benchmark's seeds 0-9, voda_K121's fresh-seed
check 10-19, the confirmation seeds 20-29) or the benchmark's starts (12345).

    python benchmarks/tuning_runs.py run k121dw --out /tmp/tune --seeds 1000-1007 --workers 2
    python benchmarks/tuning_runs.py report k121 k121dw --out /tmp/tune
    python benchmarks/tuning_runs.py csv k121dw --out /tmp/tune >> tuning_s14.csv

A run whose ``final_eval.json`` exists is not run again. Each run is its own ``camp train``
process (``python -m camp_mujoco``), so ``PYTHONPATH=SNAPSHOT`` runs the code of a snapshot.
``report`` prints, per scenario, the mean over the seeds of each run's mean full return on
the tuning starts, and the mean over the scenarios (the rule of tuning.md); then, for
every candidate after the first (the bar), the paired mean difference to the bar over the
(scenario, seed) runs both have, with its 95 % bootstrap CI (pairs resampled together):
a lead inside that CI is one lost start, not a better method (session 16, tuning.md).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camp_mujoco.cli.types import int_at_least  # noqa: E402
from camp_mujoco.experiments.metrics import paired_mean_difference_ci  # noqa: E402

SCENARIOS = ("thesis", "dense_aisles", "long_hall", "open_hall", "dead_zone", "three_cell")
TUNING_EVAL_SEED = 777
REPORTED_SEEDS = range(0, 30)  # never a tuning seed (module docstring)
_K121 = ("quantizer.params.K_max=121",)
_RB4QA100 = (*_K121, "agent.replay_batch=4", "agent.q_average=100")
_SELECT = ("training.select_starts=10", "training.select_every=50")
_DWELL = ("quantizer.params.K_max=141", "quantizer.params.loop_reserve=20", "agent.loop_split=true",
          'agent.loop_detect="dwell"', "agent.loop_patience=12", "agent.loop_tol=1.5")
#: Candidate name (as in tuning.md) -> ``--set`` overrides on top of ``--config voda``.
CANDIDATES = {
    "k121": _K121,
    "sched": (*_K121, "agent.epsilon_decay=0.996", "agent.alpha_decay=0.997"),
    "sched2": (*_K121, "agent.epsilon_decay=0.998", "agent.alpha_decay=0.9985"),
    "rb4": (*_K121, "agent.replay_batch=4"),
    "qa100": (*_K121, "agent.q_average=100"),
    "qa300": (*_K121, "agent.q_average=300"),
    "rb4qa100": _RB4QA100,
    # 17 / 19: one run gives both (19 is the selected agent, 17 the last one's curve row)
    "rb4qa100a01sel": (*_RB4QA100, "agent.alpha_min=0.01", *_SELECT),
    "rb4qa300sel": (*_K121, "agent.replay_batch=4", "agent.q_average=300", *_SELECT),
    "rb1qa100": (*_K121, "agent.replay_batch=1", "agent.q_average=100"),
    "rb4qa100t20": (*_RB4QA100, "agent.target_every=20"),
    "k121t20": (*_K121, "agent.target_every=20"),
    "rb4qa100t5": (*_RB4QA100, "agent.target_every=5"),
    "rb4qa100t20g": (*_RB4QA100, "agent.target_every=20", 'agent.target_start="goal"'),
    "k121dw": _DWELL,
    "k121dw1000": (*_DWELL, "agent.loop_start=1000"),
    "k121tr": (*_K121, "quantizer.params.track_step=0.001"),
    "k121trc": (*_K121, "quantizer.params.track_step=0.001",
                "quantizer.params.track_temperature=0.5"),
    "k121rx": (*_K121, "quantizer.params.relax_every=1000"),
    "k121rxu": (*_K121, "quantizer.params.relax_every=1000", "quantizer.params.relax_until=30000"),
    "k121rxuf": (*_K121, "quantizer.params.relax_every=1000", "quantizer.params.relax_until=30000",
                 "quantizer.params.relax_fill=true"),
    "kd121": (),  # configs/kdtree.toml as shipped (CANDIDATE_CONFIGS)
    "kd121f": ("quantizer.params.fresh_share=0.25",),
    "kd121fm": ("quantizer.params.fresh_share=0.25", "quantizer.params.max_area=50.0"),
    "k121geo": (),  # configs/voda_geo.toml: k121 with geodesic cells (commit 62d6f5a's code)
    "k121geo2": (),  # the same config, voda's novelty test fixed (candidate 36)
    "k121plan": (*_K121, "agent.plan_every=10", "agent.plan_sweeps=200"),
    "k121plan01": (*_K121, "agent.plan_every=10", "agent.plan_sweeps=200", "agent.plan_step=0.1"),
    "k121plansel": (*_K121, "agent.plan_every=10", "agent.plan_sweeps=200", *_SELECT),
    "k121plangoalsel": (*_K121, "agent.plan_every=10", "agent.plan_sweeps=200",
                        'agent.plan_start="goal"', *_SELECT),
    "k121box": (*_K121, "agent.box_scale=true"),
}
#: Candidates trained with another config than voda's.
CANDIDATE_CONFIGS = {"kd121": "kdtree", "kd121f": "kdtree", "kd121fm": "kdtree", "k121geo": "voda_geo",
                     "k121geo2": "voda_geo"}


def seed_range(text: str) -> list[int]:
    """``"1000-1007"`` -> [1000, ..., 1007]; ``"1003"`` -> [1003]."""
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def command(candidate: str, scenario: str, seed: int, episodes: int, out: Path) -> list[str]:
    """The ``camp train`` command line of one tuning run."""
    config = CANDIDATE_CONFIGS.get(candidate, "voda")
    cmd = [sys.executable, "-m", "camp_mujoco", "train", "--config", config, "--out", str(out),
           "--no-resume", "--set", f'env.scenario="{scenario}"',
           "--set", f"training.episodes={episodes}", "--set", f"training.seed={seed}",
           "--set", f"training.eval_seed={TUNING_EVAL_SEED}", "--set", "training.checkpoint_every=0"]
    for override in CANDIDATES[candidate]:
        cmd += ["--set", override]
    return cmd


def run_one(root: Path, candidate: str, scenario: str, seed: int, episodes: int) -> None:
    out = root / candidate / f"{scenario}_s{seed}"
    if (out / "final_eval.json").exists():
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    done = subprocess.run(command(candidate, scenario, seed, episodes, out), capture_output=True,
                          text=True, env={**os.environ, "MUJOCO_GL": "egl"})
    (out.parent / f"{scenario}_s{seed}.log").write_text(done.stdout[-3000:] + done.stderr[-5000:])
    print(f"{candidate} {scenario} {seed}: rc {done.returncode}, "
          f"{time.perf_counter() - start:.0f} s", flush=True)


def final_eval(root: Path, candidate: str, scenario: str, seed: int) -> dict | None:
    path = root / candidate / f"{scenario}_s{seed}" / "final_eval.json"
    return json.loads(path.read_text()) if path.exists() else None


def report(root: Path, candidates: list[str], scenarios: list[str], seeds: list[int]) -> None:
    for candidate in candidates:
        means = []
        for scenario in scenarios:
            runs = [(s, final_eval(root, candidate, scenario, s)) for s in seeds]
            runs = [(s, d["summary"]) for s, d in runs if d]
            if not runs:
                continue
            mean = sum(m["mean_full_return"] for _, m in runs) / len(runs)
            means.append(mean)
            per_seed = " ".join(f"{s}:{m['mean_full_return']:.0f}/{m['success_rate']:.1f}"
                                for s, m in runs)
            print(f"{candidate:15s} {scenario:13s} n={len(runs)} mean {mean:7.1f}  {per_seed}")
        if means:
            print(f"{candidate:15s} mean over {len(means)} scenarios: {sum(means) / len(means):.1f}")
    bar = candidates[0]
    for candidate in candidates[1:]:
        pairs = [(final_eval(root, candidate, sc, s), final_eval(root, bar, sc, s))
                 for sc in scenarios for s in seeds]
        pairs = [(c["summary"]["mean_full_return"], b["summary"]["mean_full_return"])
                 for c, b in pairs if c and b]
        if len(pairs) >= 2:
            diff, low, high = paired_mean_difference_ci(*zip(*pairs))
            print(f"{candidate} - {bar}: paired mean difference over {len(pairs)} (scenario, seed) "
                  f"runs {diff:+.1f} [{low:+.1f}, {high:+.1f}] (95 % bootstrap CI)")


def write_csv(root: Path, candidates: list[str], scenarios: list[str], seeds: list[int]) -> None:
    """Rows in the columns of ``tuning_s13.csv``: the final evaluation (the selected agent's
    with policy selection) and the last agent's, from ``curve.csv``'s row at the last
    episode (empty when the curve has none)."""
    writer = csv.writer(sys.stdout, lineterminator="\n")
    for candidate in candidates:
        for scenario in scenarios:
            for seed in seeds:
                final = final_eval(root, candidate, scenario, seed)
                if final is None:
                    continue
                m = final["summary"]
                with open(root / candidate / f"{scenario}_s{seed}" / "curve.csv", newline="") as f:
                    rows = [r for r in csv.DictReader(f) if int(r["episode"]) == final["episodes"]]
                last = ([round(float(rows[-1]["eval_mean_full_return"]), 4),
                         float(rows[-1]["eval_success_rate"])] if rows else ["", ""])
                writer.writerow([candidate, scenario, seed, round(m["mean_full_return"], 4),
                                 m["success_rate"], final["K"], final.get("selected_episode", ""),
                                 *last])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("command", choices=("run", "report", "csv"))
    parser.add_argument("candidates", nargs="+", choices=sorted(CANDIDATES))
    parser.add_argument("--out", type=Path, required=True, help="root directory of the runs")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--seeds", default="1000-1007", help="tuning seeds, e.g. 1000-1007")
    parser.add_argument("--episodes", type=int_at_least(1), default=2000)
    parser.add_argument("--workers", type=int_at_least(1), default=2)
    args = parser.parse_args(argv)
    scenarios, seeds = args.scenarios.split(","), seed_range(args.seeds)
    if set(seeds) & set(REPORTED_SEEDS):
        parser.error(f"--seeds {args.seeds} includes reported seeds (0-29)")
    if args.command == "run":
        jobs = [(c, sc, s) for sc in scenarios for s in seeds for c in args.candidates]
        with ThreadPoolExecutor(args.workers) as pool:
            list(pool.map(lambda job: run_one(args.out, *job, args.episodes), jobs))
    elif args.command == "report":
        report(args.out, args.candidates, scenarios, seeds)
    else:
        write_csv(args.out, args.candidates, scenarios, seeds)


if __name__ == "__main__":
    main()
