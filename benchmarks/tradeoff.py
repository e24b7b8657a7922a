"""The communication trade-off: oracle Pareto fronts over the reward weights (issue 14).

    python benchmarks/tradeoff.py [--scenarios thesis,...] [--betas 0,1,3,10,30,100]
        [--gammas 0,1,3,10] [--eval-starts 10] [--eval-seed 12345] [--workers 1]
        [--learners DIR,...] [--learner-labels voda,...] [--no-figures]
        [--figures pareto,trajectories,learner_trajectories] [--retrace]
        [--out benchmarks/results/tradeoff]

Solves the oracle for every (scenario, beta, gamma) with alpha = 1, evaluates each route
from the benchmark's fixed starts with the link metrics, adds A* once per scenario, and
writes ``runs/`` (one JSON per point, so a rerun resumes) and ``work/`` (thinned
trajectories); then, for every point stored under ``--out`` (this command's and earlier
ones'), ``results.md`` / ``results.csv`` and, with matplotlib, ``pareto_<scenario>.png``
and ``trajectories_<scenario>.png``. ``--learners`` adds the learners stored in ``camp
benchmark`` output directories (their reward variant read from their overrides) to the
tables and the Pareto axes. A trajectory figure whose trajectories are not all stored is
not redrawn (the committed one is kept); ``--retrace`` re-runs those points. The library
code is `camp_mujoco.experiments.tradeoff`.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from camp_mujoco.experiments.provenance import machine_line  # noqa: E402
from camp_mujoco.scenario import load_scenario, scenario_label  # noqa: E402

from camp_mujoco.experiments import tradeoff  # noqa: E402

DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "tradeoff"
SCENARIOS = ("thesis", "dense_aisles", "long_hall", "open_hall", "three_cell", "dead_zone")


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}")


def _names(text: str) -> list[str]:
    return [v.strip() for v in text.split(",") if v.strip()]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python benchmarks/tradeoff.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenarios", type=_names, default=list(SCENARIOS))
    p.add_argument("--betas", type=_floats, default=list(tradeoff.BETAS),
                   help="signal weights (>= 0)")
    p.add_argument("--gammas", type=_floats, default=list(tradeoff.GAMMAS),
                   help="handover weights (>= 0)")
    p.add_argument("--eval-starts", type=int, default=tradeoff.EVAL_STARTS)
    p.add_argument("--eval-seed", type=int, default=tradeoff.EVAL_SEED)
    p.add_argument("--workers", type=int, default=1, help="processes (at most 2 here)")
    p.add_argument("--learners", type=_names, default=[],
                   help="camp benchmark --out directories whose learner runs to add")
    p.add_argument("--learner-labels", type=_names, default=None,
                   help="only these run labels of --learners (default: every learner)")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--figures", type=_names, default=None,
                   help="only these figures: pareto, trajectories, learner_trajectories "
                        "(default: all)")
    p.add_argument("--retrace", action="store_true",
                   help="re-run the trajectory figure's points whose work/ trajectories are "
                        "not stored (each re-run is checked against its stored summary)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = p.parse_args(argv)
    from camp_mujoco.experiments.tradeoff_figures import (FIGURES, check_figures,
                                                          missing_trajectories)

    try:
        points = tradeoff.weight_grid(args.scenarios, args.betas, args.gammas)
        for s in args.scenarios:
            load_scenario(s)  # an unknown scenario fails before anything runs
        figures = check_figures(FIGURES if args.figures is None else args.figures)
    except (ValueError, FileNotFoundError, KeyError) as exc:
        p.error(str(exc))
    for d in args.learners:
        if not Path(d, "runs").is_dir():
            p.error(f"--learners {d}: no runs/ directory (not a camp benchmark --out)")
    command = "python benchmarks/tradeoff.py " + shlex.join(argv if argv is not None
                                                            else sys.argv[1:])
    retrace = []
    if args.retrace:
        stored = tradeoff.load_points(args.out)
        own = set(tradeoff.point_keys(points))
        for s in args.scenarios:
            missing = missing_trajectories(stored, s, args.out)
            retrace += [k for k in missing if k in own]
            if set(missing) - own:
                print(f"--retrace: {sorted(set(missing) - own)} are outside --betas/--gammas")
    tradeoff.run_tradeoff(points, args.out, eval_starts=args.eval_starts,
                          eval_seed=args.eval_seed, workers=args.workers, retrace=retrace)
    # the tables and figures cover every point stored under --out (earlier commands too)
    records = tradeoff.order_points(tradeoff.load_points(args.out), SCENARIOS)
    learners = tradeoff.learner_points(args.learners, args.learner_labels)
    tradeoff.write_tables(records, args.out, command.strip(), machine_line(), learners)
    print(f"wrote {args.out / 'results.md'} ({len(records)} records)")
    if not args.no_figures:
        from camp_mujoco.experiments.tradeoff_figures import write_figures

        for path in write_figures(records, args.out, learners, figures):
            print(f"wrote {path}")
        if "trajectories" in figures:
            for s in dict.fromkeys(r["scenario"] for r in records):
                missing = missing_trajectories(records, s, args.out)
                if missing:
                    print(f"kept trajectories_{scenario_label(s)}.png: no stored trajectories "
                          f"for {', '.join(missing)} (--retrace re-runs them)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
