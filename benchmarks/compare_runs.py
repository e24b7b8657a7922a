"""IQM differences between two sets of stored benchmark runs (nothing is trained).

    python benchmarks/compare_runs.py paths PER_SAMPLE_DIR BATCHED_DIR [--episodes 2000]
        [--out FILE.md]
    python benchmarks/compare_runs.py labels DIR A:B [A:B ...] [--episodes 2000]
        [--out FILE.md]

``paths``: every learner of a benchmark trained per sample (``n_envs`` 1, the default path)
against the same learner trained with ``--batched N`` in another benchmark directory.
``labels``: learner A against learner B in one benchmark directory (e.g. ``voda_cell:voda_K121``,
the serving cell in the state on and off).

``--reached`` scores each seed by its mean full return over the evaluation starts it
reached the goal from, instead of over all of them: the difference a method would make
if every lost start (a timeout or a collision) had gone like its reached ones. With the
plain score beside it, it splits a difference into what lost starts cost and what the
routes themselves cost. A seed that reaches no start has no such score, and its pair is
skipped. The table then also lists the lost starts of each side (over all seeds) and the
ratio of the mean decisions per reached start (B / A).

Both read the run records (``DIR/runs/*.json``) of ``camp benchmark``. A pair (the same
scenario) is compared only when both sides hold the same seeds, the same episode budget
and the same evaluation starts; other pairs are listed as skipped, so a partial benchmark
cannot pass for a comparison. Reported per pair: each side's mean greedy success rate,
mean handovers per evaluation episode and IQM over seeds of the mean full return (95 %
percentile-bootstrap CI), and the IQM difference (second side - first side, seeds resampled
on their own, `camp_mujoco.experiments.metrics.iqm_difference_ci`); for ``paths`` also the
mean wall time of a run on each side (comparable only under the same load).
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camp_mujoco.experiments.metrics import iqm_ci, iqm_difference_ci  # noqa: E402
from camp_mujoco.experiments.sweep import (DEEP_RL_METHODS, PLANNERS, SweepError,  # noqa: E402
                                          load_results)
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402

Runs = dict[tuple[str, str, int], dict[int, dict]]


def learner_runs(directory: Path, episodes: int) -> Runs:
    """(scenario, label, n_envs) -> {seed: record} of the learner runs stored in
    ``directory`` (read and checked by `camp_mujoco.experiments.sweep.load_results`) with
    ``episodes`` training episodes (``n_envs``: the training path, 1 per sample)."""
    if not Path(directory, "runs").is_dir():
        raise SystemExit(f"compare_runs: {Path(directory, 'runs')} is not a directory")
    try:
        records = load_results(directory)
    except SweepError as exc:
        raise SystemExit(f"compare_runs: {exc}") from None
    table: Runs = defaultdict(dict)
    for record in records:
        if record["method"] in PLANNERS + DEEP_RL_METHODS or record.get("episodes") != episodes:
            continue
        key = (record["scenario"], record["label"] or record["method"],
               int(record.get("n_envs", 1)))
        table[key][record["seed"]] = record
    return dict(table)


def _starts(record: dict) -> list[str]:
    """The overrides that fix the evaluation starts and the budget of a run."""
    return [o for o in record["overrides"] if o.startswith(("training.eval_", "training.episodes"))]


def _reached(record: dict, field: str) -> float:
    """The mean of ``field`` over the evaluation starts ``record`` reached the goal from
    (NaN if none)."""
    values = [start[field] for start in record["per_start"] if start["success"]]
    return float(np.mean(values)) if values else float("nan")


def compare_pair(name: tuple, a: dict[int, dict], b: dict[int, dict], skipped: list[str],
                 same_overrides: bool, reached: bool = False) -> dict | None:
    """One comparison row of the runs ``a`` and ``b`` ({seed: record}), or None (and a line
    in ``skipped``) when their seeds or settings differ, or with ``reached`` when a seed
    reached no start or a record has no per-start results."""
    label = " / ".join(str(n) for n in name)
    if a.keys() != b.keys():
        skipped.append(f"{label}: seeds {sorted(a)} against {sorted(b)}")
        return None
    seeds = sorted(a)
    differ = (any(a[s]["overrides"] != b[s]["overrides"] for s in seeds) if same_overrides
              else any(_starts(a[s]) != _starts(b[s]) for s in seeds))
    if differ:
        skipped.append(f"{label}: different " + ("config overrides" if same_overrides
                                                  else "budgets or evaluation starts"))
        return None

    def column(runs, field):
        return np.array([runs[s]["summary"][field] for s in seeds])

    ra, rb = column(a, "mean_full_return"), column(b, "mean_full_return")
    extra = {}
    if reached:
        if any("per_start" not in runs[s] for runs in (a, b) for s in seeds):
            skipped.append(f"{label}: a record without per-start results")
            return None
        ra, rb = (np.array([_reached(runs[s], "full_return") for s in seeds]) for runs in (a, b))
        if np.isnan(ra).any() or np.isnan(rb).any():
            skipped.append(f"{label}: a seed that reached no start")
            return None
        lost = [sum(not st["success"] for s in seeds for st in runs[s]["per_start"])
                for runs in (a, b)]
        decisions = [np.mean([_reached(runs[s], "decisions") for s in seeds]) for runs in (a, b)]
        extra = {"lost": tuple(lost), "decisions": decisions[1] / decisions[0]}
    return {**extra, "name": name, "seeds": len(seeds),
            "success": (column(a, "success_rate").mean(), column(b, "success_rate").mean()),
            "handovers": (column(a, "mean_handovers").mean(), column(b, "mean_handovers").mean()),
            "iqm": (iqm_ci(ra), iqm_ci(rb)), "diff": iqm_difference_ci(rb, ra),
            "wall": (np.mean([a[s]["wall_s"] for s in seeds]),
                     np.mean([b[s]["wall_s"] for s in seeds]))}


def compare_paths(per_sample: Runs, batched: Runs, skipped: list[str],
                  reached: bool = False) -> list[dict]:
    """Every batched (scenario, label, N) against the per-sample (scenario, label, 1)."""
    rows = []
    for scenario, label, n in sorted(k for k in batched if k[2] > 1):
        a = per_sample.get((scenario, label, 1))
        if a is not None:
            row = compare_pair((scenario, label, n), a, batched[(scenario, label, n)],
                               skipped, same_overrides=True, reached=reached)
            rows += [row] if row else []
    return rows


def compare_labels(runs: Runs, pairs: list[tuple[str, str]], skipped: list[str],
                   reached: bool = False) -> list[dict]:
    """Learner B against learner A, per scenario and training path, for each (A, B)."""
    rows = []
    for first, second in pairs:
        for scenario, label, n in sorted(runs):
            if label == first and (scenario, second, n) in runs:
                row = compare_pair((scenario, f"{second} - {first}", n), runs[(scenario, first, n)],
                                   runs[(scenario, second, n)], skipped, same_overrides=False,
                                   reached=reached)
                rows += [row] if row else []
    return rows


def _ci(value: tuple[float, float, float], sign: str = "") -> str:
    point, low, high = value
    return f"{point:{sign}.1f} [{low:{sign}.1f}, {high:{sign}.1f}]"


def markdown(title: str, rows: list[dict], skipped: list[str], sides: tuple[str, str],
             header: str, wall: bool) -> str:
    a, b = sides
    reached = bool(rows) and "lost" in rows[0]
    lines = [f"# {title}", "", header, "",
             f"| scenario | compared | N | seeds | success {a} / {b} | handovers {a} / {b} | "
             f"IQM {a} | IQM {b} | difference [95 % CI] |"
             + (f" lost starts {a} / {b} | decisions per reached start {b} / {a} |" if reached else "")
             + (" wall per run [s] |" if wall else ""),
             "|---|---|---|---|---|---|---|---|---|" + ("---|---|" if reached else "")
             + ("---|" if wall else "")]
    for r in rows:
        scenario, compared, n = r["name"]
        lines.append(f"| {scenario} | {compared} | {n} | {r['seeds']} | "
                     f"{r['success'][0]:.2f} / {r['success'][1]:.2f} | "
                     f"{r['handovers'][0]:.2f} / {r['handovers'][1]:.2f} | {_ci(r['iqm'][0])} | "
                     f"{_ci(r['iqm'][1])} | {_ci(r['diff'], '+')} |"
                     + (f" {r['lost'][0]} / {r['lost'][1]} | {r['decisions']:.2f} |" if reached else "")
                     + (f" {r['wall'][0]:.0f} / {r['wall'][1]:.0f} |" if wall else ""))

    def names(selected):
        return f" ({', '.join(r['name'][0] + '/' + r['name'][1] for r in selected)})" if selected else ""

    below = [r for r in rows if r["diff"][2] < 0]
    above = [r for r in rows if r["diff"][1] > 0]
    lines += ["", f"{len(rows)} comparisons: {b} behind (CI below 0) on {len(below)}"
              f"{names(below)}, ahead (CI above 0) on {len(above)}{names(above)}."]
    if skipped:
        lines += ["", "Skipped:", "", *(f"- {s}" for s in skipped)]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="mode", required=True)
    p_paths = sub.add_parser("paths", help="per-sample against batched training")
    p_paths.add_argument("per_sample", type=Path, help="benchmark directory trained per sample")
    p_paths.add_argument("batched", type=Path, help="benchmark directory trained with --batched")
    p_labels = sub.add_parser("labels", help="learner B against learner A in one benchmark")
    p_labels.add_argument("directory", type=Path, help="benchmark directory")
    p_labels.add_argument("pairs", nargs="+", metavar="A:B", help="learner labels, B compared to A")
    for p in (p_paths, p_labels):
        p.add_argument("--episodes", type=int, default=2000, help="training episodes compared")
        p.add_argument("--out", type=Path, help="write the table here (default: print it)")
        p.add_argument("--reached", action="store_true",
                       help="score each seed over the starts it reached only (module docstring)")
    args = parser.parse_args(argv)
    skipped: list[str] = []
    starts = ("over the benchmark's fixed evaluation starts it reached the goal from "
              "(`--reached`)" if args.reached else "on the benchmark's fixed evaluation starts")
    common = (f"IQM over seeds of each seed's mean full return {starts} (full reward), 95 % "
              "percentile-bootstrap CIs; the difference's seeds are resampled on their own.")
    if args.mode == "paths":
        rows = compare_paths(learner_runs(args.per_sample, args.episodes),
                             learner_runs(args.batched, args.episodes), skipped, args.reached)
        text = markdown("Per-sample vs batched training", rows, skipped,
                        ("per sample", "batched"),
                        f"Per sample: `{args.per_sample}`; batched: `{args.batched}`; "
                        f"{args.episodes} training episodes. {common} Difference = batched - "
                        "per sample. Wall: mean seconds per run on each side (comparable only "
                        "under the same load).", wall=True)
    else:
        pairs = []
        for pair in args.pairs:
            first, sep, second = pair.partition(":")
            if not sep or not first or not second:
                parser.error(f"a pair is A:B (two learner labels), got {pair!r}")
            pairs.append((first, second))
        rows = compare_labels(learner_runs(args.directory, args.episodes), pairs, skipped,
                              args.reached)
        text = markdown("Learner against learner", rows, skipped, ("A", "B"),
                        f"Benchmark `{args.directory}`, {args.episodes} training episodes; each "
                        f"row is B - A for the pair named `B - A`. {common}", wall=False)
    if not rows:
        raise SystemExit(f"compare_runs: nothing to compare ({len(skipped)} pairs skipped)"
                         + "".join(f"\n  {s}" for s in skipped))
    if args.out:
        atomic_write_text(args.out, text)
        print(f"wrote {args.out}")
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
