"""Ablation of value-aware Q-ODA (voda, voda_relax): each mechanism switched on or off alone.

    python benchmarks/voda_ablation.py [--method voda] [--scenarios thesis,dense_aisles]
        [--seeds 10] [--episodes 500] [--variants no_growth,...] [--workers 2]
        [--report-only] [--out benchmarks/results/voda_ablation]

Every variant is ``camp benchmark --methods <method> --set ...`` into ``<out>/<variant>/``
(resumable, one result file per run, the same 10 fixed evaluation starts and the full
reward as every benchmark run); the shipped config itself is the row ``shipped``,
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
#: the same for voda_relax (``configs/voda_relax.toml``): its three relaxation settings
#: A variant with a third element is that benchmark method's stored runs in --reference
#: (the same settings under their own name), read, never run.
RELAX_VARIANTS = {
    "no_relaxation": ("relaxation off (relax_every = 0): the stored voda_K121 runs", [], "voda_K121"),
    "no_fill": ("- fill (relax_fill = false: K from novelty growth alone)",
                ["quantizer.params.relax_fill=false"]),
    "no_end": ("- end of the relaxations (relax_until = 0: they go on all training)",
               ["quantizer.params.relax_until=0"]),
}
METHOD_VARIANTS = {"voda": VARIANTS, "voda_relax": RELAX_VARIANTS}
TITLES = {"voda": "Value-aware Q-ODA", "voda_relax": "Value-aware Q-ODA relaxed over the explored ground (voda_relax)"}


def _per_seed(records, scenario):
    return [r["summary"]["mean_full_return"] for r in records if Path(r["scenario"]).stem == scenario], \
           [r for r in records if Path(r["scenario"]).stem == scenario]


def table(scenarios, variants, seeds, episodes, out: Path, reference: Path, command: str,
          method: str = "voda") -> str:
    """The ablation table from the stored runs (nothing is computed)."""
    known = METHOD_VARIANTS[method]
    rows = [("shipped", f"the shipped {method} config", reference, [], method)]
    rows += [(name, known[name][0], reference if len(known[name]) > 2 else out / name,
              known[name][1], known[name][2] if len(known[name]) > 2 else method) for name in variants]
    lines = [f"# {TITLES[method]}: ablation (each mechanism on or off alone)", "",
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
        for name, what, where, overrides, stored in rows:
            specs = build_specs([scenario], [stored], seeds, episodes, 10, False, overrides)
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
    p.add_argument("--method", choices=sorted(METHOD_VARIANTS), default="voda")
    p.add_argument("--scenarios", default="thesis,dense_aisles")
    p.add_argument("--variants", default=None,
                   help="comma-separated (default: all of the method's): "
                        + "; ".join(f"{m}: {','.join(v)}" for m, v in METHOD_VARIANTS.items()))
    p.add_argument("--seeds", type=int_at_least(1), default=10)
    p.add_argument("--episodes", type=int_at_least(1), default=500)
    p.add_argument("--workers", type=int_at_least(1), default=2)
    p.add_argument("--out", type=Path, default=HERE / "results" / "voda_ablation")
    p.add_argument("--reference", type=Path, default=HERE / "results" / "grid_vs_oda",
                   help="where the shipped config's runs are stored (default: %(default)s)")
    p.add_argument("--report-only", action="store_true", help="tabulate stored runs only")
    args = p.parse_args(argv)
    scenarios = [s for s in args.scenarios.split(",") if s]
    known = METHOD_VARIANTS[args.method]
    variants = [v for v in (args.variants or ",".join(known)).split(",") if v]
    unknown = [v for v in variants if v not in known]
    if unknown:
        p.error(f"unknown variants {unknown} of {args.method}; known: {', '.join(known)}")
    if not args.report_only:
        for name in (v for v in variants if len(known[v]) == 2):
            run_benchmark(scenarios, [args.method], seeds=args.seeds, episodes=args.episodes,
                          overrides=known[name][1], workers=args.workers,
                          out=args.out / name, figures=False, command="voda_ablation")
    command = "python benchmarks/voda_ablation.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = table(scenarios, variants, args.seeds, args.episodes, args.out, args.reference, command.strip(),
                 args.method)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "results.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
