"""Ablation of value-aware Q-ODA (voda): each mechanism switched on or off alone.

    python benchmarks/voda_ablation.py [--scenarios thesis,dense_aisles] [--seeds 10]
        [--episodes 500] [--variants no_growth,...] [--workers 2] [--report-only]
        [--out benchmarks/results/voda_ablation]

Every variant is ``camp benchmark --methods voda --set ...`` into ``<out>/<variant>/``
(resumable, one result file per run, the same 10 fixed evaluation starts and the full
reward as every benchmark run); the shipped ``voda`` config itself is the row ``shipped``,
read from ``--reference`` (the main benchmark's output, where the same runs are stored) when
it is there. The table (``<out>/results.md``) gives, per scenario and variant, the IQM over
seeds of each seed's mean full return with its 95 % bootstrap CI, the IQM difference to the
shipped config with its CI, the success rate and the final K.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from camp_mujoco.cli.types import int_at_least
from camp_mujoco.experiments.benchmark import build_specs, run_benchmark
from camp_mujoco.experiments.provenance import machine_line
from camp_mujoco.experiments.metrics import iqm_ci, iqm_difference_ci
from camp_mujoco.experiments.sweep import load_results
from camp_mujoco.files.atomic import atomic_write_text

HERE = Path(__file__).resolve().parent
#: variant -> (what it changes, --set overrides) relative to the shipped voda config
VARIANTS = {
    "no_growth": ("novelty growth off (K <= anneal_K_max = 16)",
                  ["quantizer.params.novelty_radius=0.0"]),
    "full_annealing_budget": ("ODA anneals up to K_max = 150 (plain ODA's budget), growth in what is left",
                              ["quantizer.params.anneal_K_max=150"]),
    "value_gated_bifurcation": ("+ value-gated bifurcation (split_test)",
                                ["quantizer.params.split_test=true"]),
    "value_refinement": ("+ value refinement after annealing (refine_every = 500)",
                         ["quantizer.params.refine_every=500"]),
    "prioritised_feed": ("+ abs(TD)-prioritised quantizer feed (vq_priority = 1)",
                         ["agent.vq_priority=1.0"]),
    "paced_annealing": ("+ paced annealing (pace, max_level_steps = 20000)",
                        ["quantizer.params.pace=true", "quantizer.params.max_level_steps=20000"]),
}


def _per_seed(records, scenario):
    return [r["summary"]["mean_full_return"] for r in records if Path(r["scenario"]).stem == scenario], \
           [r for r in records if Path(r["scenario"]).stem == scenario]


def table(scenarios, variants, seeds, episodes, out: Path, reference: Path, command: str) -> str:
    """The ablation table from the stored runs (nothing is computed)."""
    rows = [("shipped", "the shipped voda config", reference, [])]
    rows += [(name, VARIANTS[name][0], out / name, VARIANTS[name][1]) for name in variants]
    lines = ["# Value-aware Q-ODA: ablation (each mechanism on or off alone)", "",
             f"Command: `{command}`", "", f"Machine: {machine_line()}.", "",
             f"{episodes} training episodes, seeds 0-{seeds - 1}, the benchmark's 10 fixed "
             "evaluation starts, full reward. IQM over seeds of each seed's mean full return, 95 % "
             "bootstrap CI; difference = IQM(variant) - IQM(shipped), seeds resampled "
             "independently. A row with fewer seeds than the others did not finish.", "",
             "| scenario | variant | what changes | seeds | K | IQM full return [95 % CI] | "
             "difference to shipped [95 % CI] | success |",
             "|---|---|---|---|---|---|---|---|"]
    for scenario in scenarios:
        base = None
        for name, what, where, overrides in rows:
            specs = build_specs([scenario], ["voda"], seeds, episodes, 10, False, overrides)
            records = load_results(where, specs) if where.is_dir() else []
            if not records:
                lines.append(f"| {scenario} | {name} | {what} | 0 | - | not run | - | - |")
                continue
            returns = [r["summary"]["mean_full_return"] for r in records]
            point, low, high = iqm_ci(returns)
            ks = [r.get("K") for r in records if r.get("K") is not None]
            success = sum(r["summary"]["success_rate"] for r in records) / len(records)
            if name == "shipped":
                base, diff = returns, "-"
            elif base is not None:
                d, dl, dh = iqm_difference_ci(returns, base)
                diff = f"{d:+.1f} [{dl:+.1f}, {dh:+.1f}]"
            else:
                diff = "-"
            k = f"{sum(ks) / len(ks):.0f}" if ks else "-"
            lines.append(f"| {scenario} | {name} | {what} | {len(records)} | {k} | "
                         f"{point:.1f} [{low:.1f}, {high:.1f}] | {diff} | {success:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python benchmarks/voda_ablation.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", default="thesis,dense_aisles")
    p.add_argument("--variants", default=",".join(VARIANTS), help=f"from {','.join(VARIANTS)}")
    p.add_argument("--seeds", type=int_at_least(1), default=10)
    p.add_argument("--episodes", type=int_at_least(1), default=500)
    p.add_argument("--workers", type=int_at_least(1), default=2)
    p.add_argument("--out", type=Path, default=HERE / "results" / "voda_ablation")
    p.add_argument("--reference", type=Path, default=HERE / "results" / "grid_vs_oda",
                   help="where the shipped config's runs are stored (default: %(default)s)")
    p.add_argument("--report-only", action="store_true", help="tabulate stored runs only")
    args = p.parse_args(argv)
    scenarios = [s for s in args.scenarios.split(",") if s]
    variants = [v for v in args.variants.split(",") if v]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        p.error(f"unknown variants {unknown}; known: {', '.join(VARIANTS)}")
    if not args.report_only:
        for name in variants:
            run_benchmark(scenarios, ["voda"], seeds=args.seeds, episodes=args.episodes,
                          overrides=VARIANTS[name][1], workers=args.workers,
                          out=args.out / name, figures=False, command="voda_ablation")
    command = "python benchmarks/voda_ablation.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = table(scenarios, variants, args.seeds, args.episodes, args.out, args.reference, command.strip())
    atomic_write_text(args.out / "results.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
