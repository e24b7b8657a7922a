"""``camp benchmark``: its argparse definition and the command (the sweep itself, the
method tables and the result tables live in `camp_mujoco.experiments.benchmark`).

``--executor`` chooses where the runs execute (``process``, ``ray`` or ``serial``, i.e.
`camp_mujoco.experiments.sweep.BACKENDS`); the old name ``--backend`` still works and
prints a deprecation note (``--backend`` means the simulator in ``camp record``).
``benchmarks/grid_vs_oda.py`` is `main` with another ``--out`` default.
"""

from __future__ import annotations

import argparse
import shlex
import sys

from camp_mujoco.cli.types import csv_list as _csv_list
from camp_mujoco.cli.types import int_at_least
from camp_mujoco.experiments.benchmark import (DEFAULT_DEEP_RL_STEPS, DEFAULT_OUT, METHODS,
                                               run_benchmark)
from camp_mujoco.experiments.sweep import BACKENDS as EXECUTORS
from camp_mujoco.experiments.sweep import DEEP_RL_METHODS

__all__ = ["EXECUTORS", "add_benchmark_parser", "cmd_benchmark", "main"]

_positive_int = int_at_least(1)
_DEPRECATED_BACKEND = ("camp benchmark: --backend is deprecated (it names the executor here, "
                       "the simulator in camp record); use --executor")


class _DeprecatedExecutor(argparse.Action):
    """``--backend X``: sets ``executor`` and remembers that the old name was used."""

    def __call__(self, parser, namespace, values, option_string=None):
        namespace.executor = values
        namespace.deprecated_backend = True


def _add_arguments(p: argparse.ArgumentParser, default_out: str) -> None:
    from camp_mujoco.scenario import list_scenarios

    p.add_argument("--scenarios", type=_csv_list, default=list_scenarios(), metavar="A,B,...",
                   help="comma-separated scenario names or TOML paths "
                        f"(default: all shipped: {','.join(list_scenarios())})")
    p.add_argument("--methods", type=_csv_list, default=list(METHODS), metavar="M1,M2,...",
                   help=f"comma-separated methods from {','.join(METHODS)} (default: all); "
                        "grid_K<n> is grid Q-learning with n cells, astar and oracle are the "
                        "map-aware planners; also selectable: the deep-RL baselines "
                        f"{','.join(DEEP_RL_METHODS)} (pip install 'camp-mujoco[sb3]'; dqn "
                        "and ppo on the blind track, maskable_ppo on the masked track)")
    p.add_argument("--deep-rl-steps", type=_positive_int, default=DEFAULT_DEEP_RL_STEPS,
                   metavar="N", help="training decisions of each deep-RL run (default: "
                                     "%(default)s)")
    p.add_argument("--seeds", type=_positive_int, default=10, metavar="N",
                   help="training seeds per learner, 0..N-1 (>= 10 for claims; default: "
                        "%(default)s)")
    p.add_argument("--first-seed", type=int_at_least(0), default=0, metavar="S",
                   help="first training seed: learners train on seeds S..S+N-1 (default: "
                        "%(default)s); a confirmation on seeds nobody has tuned on sets it, "
                        "e.g. 20")
    p.add_argument("--episodes", type=_positive_int, default=400, metavar="N",
                   help="training episodes per learner run (default: %(default)s)")
    p.add_argument("--eval-starts", type=_positive_int, default=10, metavar="N",
                   help="fixed evaluation starts, the same for every method (default: "
                        "%(default)s)")
    p.add_argument("--reward-variants", action="store_true",
                   help="also train Q-ODA on the motion-only and motion+signal rewards "
                        "(scored with the full reward)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="config override for every learner run, e.g. --set agent.alpha=0.3 "
                        "(checked before anything runs); repeatable")
    p.add_argument("--batched", type=_positive_int, default=1, metavar="N",
                   help="train the Q-learners on N parallel episodes of the native vector env "
                        "(batched Q and quantizer updates; another learner than the per-sample "
                        "one, stored under its own run keys; not for the masked learners). "
                        "Default 1: the per-sample loop, which produced the published tables "
                        "(batching changes what the grid learns, see README)")
    p.add_argument("--executor", default="process", choices=EXECUTORS,
                   help="where runs execute: a local process pool (default), Ray (needs the "
                        "'ray' extra; connects to RAY_ADDRESS when set) or this process")
    p.add_argument("--backend", dest="executor", choices=EXECUTORS, action=_DeprecatedExecutor,
                   help="deprecated name of --executor")
    p.set_defaults(deprecated_backend=False)
    p.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                   help="parallel runs (default: the number of cores)")
    p.add_argument("--report-only", action="store_true",
                   help="compute nothing: write the tables and figures from the runs of this "
                        "selection already stored in --out (the seeds column shows how many)")
    p.add_argument("--no-figures", dest="figures", action="store_false",
                   help="write the tables only")
    p.add_argument("--no-progress", dest="progress", action="store_false", default=None,
                   help="no progress bar")
    p.add_argument("--out", default=default_out, metavar="DIR",
                   help="output directory; re-running with the same DIR resumes and reuses "
                        "finished runs (default: %(default)s)")


def add_benchmark_parser(commands, default_out: str = DEFAULT_OUT) -> argparse.ArgumentParser:
    p = commands.add_parser(
        "benchmark", help="the grid-vs-ODA comparison: scenarios x methods x seeds, resumable",
        description=("Train and evaluate every method on every scenario (learners for each "
                     "seed) and write results.md (IQM with 95 %% bootstrap CIs, fraction of "
                     "the oracle's return), results.csv and figures into --out. Runs are "
                     "stored one file each under DIR/runs, so an interrupted benchmark resumes "
                     "without redoing finished runs."))
    _add_arguments(p, default_out)
    p.set_defaults(func=cmd_benchmark, prog="camp benchmark")
    return p


def _command_line(args) -> str:
    parts = ["--scenarios", ",".join(args.scenarios), "--methods",
             ",".join(args.methods), "--seeds", str(args.seeds)]
    if args.first_seed:
        parts += ["--first-seed", str(args.first_seed)]
    parts += ["--episodes", str(args.episodes), "--eval-starts", str(args.eval_starts)]
    if any(m in DEEP_RL_METHODS for m in args.methods):
        parts += ["--deep-rl-steps", str(args.deep_rl_steps)]
    if args.reward_variants:
        parts.append("--reward-variants")
    for item in args.overrides:
        parts += ["--set", item]
    if args.batched > 1:
        parts += ["--batched", str(args.batched)]
    parts += ["--executor", args.executor]
    if args.report_only:
        parts.append("--report-only")
    return " ".join([args.prog] + [shlex.quote(p) for p in parts])


def cmd_benchmark(args) -> int:
    from camp_mujoco.files.atomic import check_output_dir

    if getattr(args, "deprecated_backend", False):
        print(_DEPRECATED_BACKEND, file=sys.stderr)
    out = check_output_dir(args.out)
    result = run_benchmark(args.scenarios, args.methods, seeds=args.seeds,
                           episodes=args.episodes, eval_starts=args.eval_starts,
                           reward_variants=args.reward_variants, overrides=args.overrides,
                           backend=args.executor, workers=args.workers, out=out,
                           figures=args.figures, command=_command_line(args),
                           progress=args.progress, report_only=args.report_only,
                           deep_rl_steps=args.deep_rl_steps, n_envs=args.batched,
                           first_seed=args.first_seed)
    print(f"{len(result['computed'])} runs computed, {len(result['skipped'])} reused")
    if result["missing"]:
        print(f"{len(result['missing'])} runs of this selection are not stored yet (not in the tables)")
    for path in result["figures"]:
        print(f"wrote {path}")
    print(f"wrote {out / 'results.md'} and {out / 'results.csv'}")
    return 0


def main(argv: list[str] | None = None, prog: str = "camp benchmark",
         default_out: str = DEFAULT_OUT) -> int:
    """``camp benchmark`` as a standalone program (``benchmarks/grid_vs_oda.py``); user
    errors print one line and return 2, like ``camp``."""
    from camp_mujoco.cli.guard import run_guarded

    from camp_mujoco.experiments import benchmark

    parser = argparse.ArgumentParser(prog=prog, description=benchmark.__doc__.splitlines()[0])
    _add_arguments(parser, default_out)
    parser.set_defaults(func=cmd_benchmark, prog=prog)
    return run_guarded(parser.parse_args(argv))
