"""The equal-K comparison as a function of the budget, from stored benchmark runs (nothing
is trained).

    python benchmarks/matched_budgets.py DIR [--learner voda] [--episodes 2000]
        [--out-md FILE.md] [--out-png FILE.png]

For every matched budget ``<learner>_K<k>`` (`camp_mujoco.experiments.benchmark.MATCHED_BUDGETS`,
K_max = the k-cell grid's K) stored in ``DIR/runs/`` next to its ``grid_K<k>``: per scenario
the IQM difference of the per-seed mean full returns (learner - grid, 95 % percentile-
bootstrap CI, seeds resampled on their own; the benchmark's "same K_max" row), both greedy
success rates and the learner's mean final K. A budget is listed only where both sides hold
the same seeds at the same episode budget. The markdown table goes to ``--out-md`` (default:
stdout), the figure (one panel per scenario, the difference against k) to ``--out-png``.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camp_mujoco.experiments.benchmark import (MATCHED_BUDGETS, aggregate,  # noqa: E402
                                                oda_vs_equal_k_grid)
from camp_mujoco.experiments.sweep import load_results  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402
from camp_mujoco.scenario import scenario_label  # noqa: E402


def budget_rows(records: list[dict], learner: str, episodes: int | None) -> list[dict]:
    """One row per (scenario, k) with both sides on the same seeds: the "same K_max" row of
    `oda_vs_equal_k_grid` plus ``k``."""
    if episodes is not None:
        records = [r for r in records if r.get("episodes") == episodes]
    # seeds in order, as `camp benchmark` lists them: the bootstrap CIs are then its own
    records = sorted(records, key=lambda r: (r["scenario"], r["label"], r["seed"]))
    labels = {label: k for label, (config, k) in MATCHED_BUDGETS.items() if config == learner}
    seeds: dict[tuple[str, str], set[int]] = defaultdict(set)
    for r in records:
        seeds[(scenario_label(r["scenario"]), r["label"])].add(int(r["seed"]))
    rows = []
    for row in oda_vs_equal_k_grid(records, aggregate(records)):
        k = labels.get(row["learner"])
        if k is None or row["basis"] != "same K_max":
            continue
        if seeds[(row["scenario"], row["learner"])] != seeds[(row["scenario"], row["grid"])]:
            continue
        rows.append({**row, "k": k})
    return sorted(rows, key=lambda r: (r["scenario"], r["k"]))


def markdown(rows: list[dict], learner: str) -> str:
    lines = [f"| scenario | K | {learner} - grid [95 % CI] | {learner} success | grid success "
             f"| {learner} final K | seeds |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        mark = " **ahead**" if r["ci_low"] > 0 else (" **behind**" if r["ci_high"] < 0 else "")
        lines.append(f"| {r['scenario']} | {r['k']} | {r['difference']:+.1f} "
                     f"[{r['ci_low']:+.1f}, {r['ci_high']:+.1f}]{mark} | {r['oda_success']:.2f} "
                     f"| {r['grid_success']:.2f} | {r['oda_K']:.0f} | {r['oda_seeds']} |")
    per_k: dict[int, list[str]] = defaultdict(list)
    for r in rows:
        per_k[r["k"]].append("ahead" if r["ci_low"] > 0 else "behind" if r["ci_high"] < 0
                             else "level")
    lines += ["", "| K | ahead (CI > 0) | level | behind (CI < 0) |", "|---|---|---|---|"]
    for k, verdicts in sorted(per_k.items()):
        lines.append(f"| {k} | {verdicts.count('ahead')} | {verdicts.count('level')} "
                     f"| {verdicts.count('behind')} |")
    return "\n".join(lines) + "\n"


def figure(rows: list[dict], learner: str, path: Path) -> None:
    from camp_mujoco.experiments.figures import pyplot, save_figure

    plt = pyplot()
    scenarios = sorted({r["scenario"] for r in rows})
    cols = min(3, len(scenarios))
    fig, axes = plt.subplots((len(scenarios) + cols - 1) // cols, cols, squeeze=False,
                             figsize=(4.2 * cols, 3.2 * ((len(scenarios) + cols - 1) // cols)))
    for i, (ax, scenario) in enumerate(zip(axes.flat, scenarios)):
        mine = [r for r in rows if r["scenario"] == scenario]
        ks = [r["k"] for r in mine]
        diff = [r["difference"] for r in mine]
        err = [[r["difference"] - r["ci_low"] for r in mine],
               [r["ci_high"] - r["difference"] for r in mine]]
        ax.errorbar(ks, diff, yerr=err, marker="o", capsize=3)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(ks)
        ax.set_title(scenario)
        ax.set_xlabel("K (grid cells = K_max)")
        if i % cols == 0:
            ax.set_ylabel(f"{learner} - grid, IQM full return")
    for ax in list(axes.flat)[len(scenarios):]:
        ax.set_visible(False)
    fig.suptitle(f"{learner} against the grid of the same K (95 % bootstrap CI over seeds)")
    fig.tight_layout()
    save_figure(fig, path, plt)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dir", type=Path, help="a camp benchmark --out directory")
    parser.add_argument("--learner", default="voda",
                        choices=sorted({config for config, _ in MATCHED_BUDGETS.values()}))
    parser.add_argument("--episodes", type=int, default=None, help="only runs of this budget")
    parser.add_argument("--out-md", type=Path)
    parser.add_argument("--out-png", type=Path)
    args = parser.parse_args(argv)
    rows = budget_rows(load_results(args.dir), args.learner, args.episodes)
    if not rows:
        raise SystemExit(f"{args.dir}: no {args.learner}_K<k> runs with their grid_K<k> on the "
                         "same seeds")
    text = markdown(rows, args.learner)
    if args.out_md:
        atomic_write_text(args.out_md, text)
    else:
        print(text, end="")
    if args.out_png:
        figure(rows, args.learner, args.out_png)


if __name__ == "__main__":
    main()
