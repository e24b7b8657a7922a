"""``camp train`` and ``camp eval``: argument definitions and implementations.

``cli.build_parser`` registers them with `add_train_parser` / `add_eval_parser`; errors in
user input are ``ConfigError`` / ``CheckpointError`` (ValueErrors of camp_mujoco), which
``cli.main`` prints as one line with exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from camp_mujoco.cli.types import int_at_least

__all__ = ["add_train_parser", "add_eval_parser", "cmd_train", "cmd_eval"]


def add_train_parser(commands) -> argparse.ArgumentParser:
    p = commands.add_parser(
        "train", help="train a hybrid Q-learning agent (Q-ODA, grid, SVQ, SOM) on CampNav",
        description="Train a hybrid Q-learning agent from a run configuration (TOML). Writes "
                    "checkpoint.npz (periodic), agent.npz (final agent), curve.csv (greedy "
                    "learning curve), final_eval.json, final_trajectories.npz (the final "
                    "greedy rollouts) and config.json into --out. Re-running the same command "
                    "resumes from the checkpoint; an unreadable checkpoint or one written with "
                    "another config is an error that leaves --out untouched.")
    from camp_mujoco.experiments.config import list_configs

    p.add_argument("--config", default="oda", metavar="NAME|PATH",
                   help=f"shipped config name ({', '.join(list_configs())}) or path to a "
                        "TOML file (default: %(default)s)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one config value, dotted key and TOML value, e.g. "
                        "--set training.episodes=50 --set quantizer.params.bins=[6,6]; repeatable")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default: runs/<env>__<scenario>__<quantizer>__seed<seed>)")
    p.add_argument("--no-resume", dest="resume", action="store_false",
                   help="start afresh even if DIR holds a checkpoint (it is overwritten)")
    p.add_argument("--batched", type=int_at_least(1), default=None, metavar="N",
                   help="train on N parallel episodes of the native vector env "
                        "(camp_mujoco/CampNav-v0 only; batched Q and quantizer updates, see "
                        "camp_mujoco.experiments.batched_training); default: the per-sample "
                        "single-env loop. A checkpoint resumes only with the same N")
    p.set_defaults(func=cmd_train)
    return p


def add_eval_parser(commands) -> argparse.ArgumentParser:
    p = commands.add_parser(
        "eval", help="evaluate a trained agent greedily from fixed starts",
        description="Run the greedy policy of a checkpoint (agent.npz or checkpoint.npz of camp "
                    "train) from fixed evaluation starts and report the metrics under the full "
                    "reward. The environment is the one the agent was trained on unless "
                    "--env-id says otherwise (e.g. camp_mujoco/CampNavMujoco-v0 for physics).")
    p.add_argument("--checkpoint", required=True, metavar="PATH", help="agent checkpoint (.npz)")
    p.add_argument("--env-id", default=None, metavar="ID",
                   help="environment id (default: the training env; choices: "
                        "camp_mujoco/CampNav-v0, camp_mujoco/CampNavMujoco-v0)")
    p.add_argument("--starts", type=int_at_least(1), default=None, metavar="N",
                   help="number of evaluation starts (default: training.eval_starts of the run)")
    p.add_argument("--seed", type=int_at_least(0), default=None, metavar="S",
                   help="seed of the evaluation starts (default: training.eval_seed of the run)")
    p.add_argument("--out", default=None, metavar="FILE.json",
                   help="write per-start metrics and aggregates to this JSON file")
    p.set_defaults(func=cmd_eval)
    return p


def cmd_train(args) -> int:
    from camp_mujoco.experiments.config import load_config
    from camp_mujoco.experiments.training import train
    from camp_mujoco.files.atomic import check_output_dir

    config = load_config(args.config, args.overrides)
    out = Path(args.out) if args.out else Path("runs") / config.run_name()
    check_output_dir(out)
    if args.batched is None:
        print(f"camp train: {config.run_name()} ({config.source}) -> {out}")
        final = train(config, out, resume=args.resume)
    else:
        from camp_mujoco.experiments.batched_training import train_batched

        print(f"camp train: {config.run_name()} ({config.source}), {args.batched} parallel "
              f"episodes -> {out}")
        final = train_batched(config, out, args.batched, resume=args.resume)
    s = final["summary"]
    print(f"episodes {final['episodes']}  K {final['K']}  success {s['success_rate']:.2f}  "
          f"mean full return {s['mean_full_return']:.1f}  decisions/s {final['decisions_per_s']:.0f}")
    print(f"wrote {out / 'agent.npz'}, {out / 'curve.csv'}, {out / 'final_eval.json'}")
    return 0


def _safe(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def cmd_eval(args) -> int:
    import gymnasium as gym

    from camp_mujoco.agents import CheckpointError
    from camp_mujoco.envs import ENV_IDS
    from camp_mujoco.experiments.config import config_from_dict
    from camp_mujoco.experiments.evaluation import evaluate, evaluation_starts, summarize
    from camp_mujoco.experiments.training import check_agent_fits_env, greedy_policy, load_checkpoint
    from camp_mujoco.files.atomic import atomic_write_text, check_output_file

    if args.out:  # before the evaluation, not after it
        check_output_file(args.out, (".json",), create_parent=True)
    agent, state = load_checkpoint(args.checkpoint)
    if state is not None:
        config = config_from_dict(state["config"], source=f"{args.checkpoint} (training_state)")
    else:  # a bare agent.save file: the default env and evaluation starts
        config = config_from_dict({}, source="defaults")
    env_id = args.env_id or config.env.id
    if env_id not in ENV_IDS:
        raise CheckpointError(f"--env-id {env_id!r}: unknown environment; valid: {sorted(ENV_IDS)}")
    n = config.training.eval_starts if args.starts is None else args.starts
    seed = config.training.eval_seed if args.seed is None else args.seed
    if n < 1:
        raise CheckpointError(f"--starts {n}: must be >= 1")
    env = gym.make(env_id, **config.env.make_kwargs())
    try:
        check_agent_fits_env(agent, state, env, args.checkpoint)
    except CheckpointError:
        env.close()
        raise
    starts = evaluation_starts(env, n, seed)
    metrics = evaluate(greedy_policy(agent, env), env, starts)
    env.close()
    summary = summarize(metrics)
    print(f"camp eval: {args.checkpoint} on {env_id} ({config.env.scenario}), {n} starts (seed {seed})")
    for key, value in summary.items():
        print(f"  {key:<26} {value:.3f}" if isinstance(value, float) else f"  {key:<26} {value}")
    if args.out:
        doc = {"checkpoint": str(args.checkpoint), "env_id": env_id, "scenario": config.env.scenario,
               "starts_seed": seed, "K": int(agent.quantizer.K), "episodes": agent.episodes,
               "summary": {k: _safe(v) for k, v in summary.items()},
               "per_start": [{"start": list(s), **{k: _safe(v) for k, v in m.as_dict().items()}}
                             for s, m in zip(starts, metrics)]}
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, json.dumps(doc, indent=2) + "\n")
        print(f"wrote {args.out}")
    return 0
