"""The communication trade-off: oracle Pareto fronts over the reward weights (issue 14).

    python benchmarks/tradeoff.py [--scenarios thesis,...] [--betas 0,1,3,10,30,100]
        [--gammas 0,1,3,10] [--eval-starts 10] [--eval-seed 12345] [--workers 1]
        [--learners DIR,...] [--learner-labels voda,...] [--no-figures]
        [--out benchmarks/results/tradeoff]

Solves the oracle for every (scenario, beta, gamma) with alpha = 1, evaluates each route
from the benchmark's fixed starts with the link metrics, adds A* once per scenario, and
writes ``runs/`` (one JSON per point, so a rerun resumes) and ``work/`` (thinned
trajectories); then, for every point stored under ``--out`` (this command's and earlier
ones'), ``results.md`` / ``results.csv`` and, with matplotlib, ``pareto_<scenario>.png``
and ``trajectories_<scenario>.png``. ``--learners`` adds the learners stored in ``camp
benchmark`` output directories (their reward variant read from their overrides) to the
tables and the Pareto axes. The library code is `camp_mujoco.experiments.tradeoff`.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from camp_mujoco.experiments.provenance import machine_line  # noqa: E402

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
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = p.parse_args(argv)
    try:
        points = tradeoff.weight_grid(args.scenarios, args.betas, args.gammas)
        from camp_mujoco.scenario import load_scenario

        for s in args.scenarios:
            load_scenario(s)  # an unknown scenario fails before anything runs
    except (ValueError, FileNotFoundError, KeyError) as exc:
        p.error(str(exc))
    for d in args.learners:
        if not Path(d, "runs").is_dir():
            p.error(f"--learners {d}: no runs/ directory (not a camp benchmark --out)")
    command = "python benchmarks/tradeoff.py " + shlex.join(argv if argv is not None
                                                            else sys.argv[1:])
    tradeoff.run_tradeoff(points, args.out, eval_starts=args.eval_starts,
                          eval_seed=args.eval_seed, workers=args.workers)
    # the tables and figures cover every point stored under --out (earlier commands too)
    records = tradeoff.order_points(tradeoff.load_points(args.out), SCENARIOS)
    learners = tradeoff.learner_points(args.learners, args.learner_labels)
    tradeoff.write_tables(records, args.out, command.strip(), machine_line(), learners)
    print(f"wrote {args.out / 'results.md'} ({len(records)} records)")
    if not args.no_figures:
        from camp_mujoco.experiments.tradeoff_figures import write_figures

        for path in write_figures(records, args.out, learners):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
