"""Sweeps: many independent runs, stored one result file per run, resumable.

A run is a `RunSpec` (method, scenario, seed, config overrides). `run_one(spec, work_dir)`
is a pure function of the spec (training is seeded, evaluation starts are fixed), so a
sweep can execute runs in any order, on any worker, and an interrupted sweep picks up
where it stopped: `run_sweep` stores each result as ``<out>/runs/<key>.json`` (atomically,
as soon as the run ends), where ``key`` is a hash of the spec, and skips every spec whose
result file exists.

Methods: a shipped or user training config (``"grid"``, ``"svq"``, ``"som"``, ``"oda"`` or
a TOML path; the agent is trained, then evaluated greedily), or a map-aware planner
(``"astar"``, ``"oracle"``; evaluated directly). Every method is evaluated on the same
starts (``training.eval_starts`` / ``training.eval_seed`` of the spec's config; for
planners `PLANNER_EVAL`) and scored with the full reward.

Backends: ``"serial"`` (in this process), ``"process"`` (a local process pool, the default)
and ``"ray"`` (optional extra; connects to ``RAY_ADDRESS`` when it is set).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

from camp_mujoco.io.atomic import atomic_write_text

__all__ = ["PLANNERS", "PLANNER_EVAL", "RunSpec", "SweepError", "planner_policy", "run_one", "run_sweep",
           "load_results"]

PLANNERS = ("astar", "oracle")
#: Evaluation starts of planner runs, matching the shipped training configs.
PLANNER_EVAL = {"eval_starts": 10, "eval_seed": 12345}
BACKENDS = ("serial", "process", "ray")


class SweepError(ValueError):
    """A sweep specification is invalid (unknown method, scenario or backend)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        method: training config name or path, or a planner name (`PLANNERS`).
        scenario: shipped scenario name or TOML path.
        seed: training seed (planners are deterministic and ignore it, but it is kept so
            that every method has the same number of rows).
        overrides: extra ``key=value`` config overrides (e.g. a grid budget or reward weights).
        label: a readable name for reports (e.g. ``"grid_K49"``); part of the key.
    """

    method: str
    scenario: str
    seed: int = 0
    overrides: tuple[str, ...] = ()
    label: str = ""

    @property
    def key(self) -> str:
        """Stable identifier of the spec: 16 hex digits of SHA-256 of its JSON."""
        text = json.dumps(asdict(self), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def name(self) -> str:
        return self.label or self.method


def planner_policy(name: str, env):
    """The map-aware planner ``name`` (`PLANNERS`) as a policy for ``env`` (the oracle is
    solved here, about 20 s per scenario)."""
    if name == "astar":
        from camp_mujoco.planners.astar import AStarPolicy

        return AStarPolicy(env)
    from camp_mujoco.planners.decision_model import DecisionModel
    from camp_mujoco.planners.oracle import OraclePolicy, solve_oracle

    u = env.unwrapped
    model = DecisionModel.from_backend("kinematic", step_length=u.step_length,
                                       params=u.robot_params)
    solution = solve_oracle(u.layout, u.radio_map, u.scenario.radio_config, model,
                            weights=u.reward_weights, params=u.reward_params)
    return OraclePolicy(env, solution)


def run_one(spec: RunSpec, work_dir: str | os.PathLike) -> dict:
    """Execute one run and return its result record (spec, summary, per-start metrics,
    wall time). Training artefacts go to ``work_dir``."""
    import gymnasium as gym

    import camp_mujoco  # noqa: F401  (registers the envs)
    from camp_mujoco.experiments.config import load_config
    from camp_mujoco.experiments.evaluation import evaluate, evaluation_starts, summarize
    from camp_mujoco.experiments.training import train

    start = time.perf_counter()
    record = {"key": spec.key, **asdict(spec), "overrides": list(spec.overrides)}
    if spec.method in PLANNERS:
        kwargs, evaluation = {}, dict(PLANNER_EVAL)
        for item in spec.overrides:  # planners take the reward and the evaluation starts
            name, _, value = item.partition("=")
            if name == "env.reward_weights":
                kwargs["reward_weights"] = tuple(json.loads(value))
            elif name in ("training.eval_starts", "training.eval_seed"):
                evaluation[name.split(".")[1]] = int(value)
            else:
                raise SweepError(f"planner runs take env.reward_weights, training.eval_starts "
                                 f"and training.eval_seed overrides only, got {item!r}")
        env = gym.make("camp_mujoco/CampNav-v0", scenario=spec.scenario, **kwargs)
        policy = planner_policy(spec.method, env)
        starts = evaluation_starts(env, evaluation["eval_starts"], evaluation["eval_seed"])
        metrics = evaluate(policy, env, starts)
        env.close()
        record["summary"] = summarize(metrics)
        record["per_start"] = [{"start": list(s), **m.as_dict()} for s, m in zip(starts, metrics)]
    else:
        overrides = list(spec.overrides) + [f'env.scenario="{spec.scenario}"',
                                            f"training.seed={spec.seed}"]
        config = load_config(spec.method, overrides)
        final = train(config, Path(work_dir), resume=True, progress=False)
        record["summary"] = final["summary"]
        record["per_start"] = final["per_start"]
    record["wall_s"] = time.perf_counter() - start
    return record


def _result_path(out_dir: Path, spec: RunSpec) -> Path:
    return out_dir / "runs" / f"{spec.key}.json"


def _execute(spec_dict: dict, out_dir: str) -> dict:
    """Worker entry point (module level so process pools can pickle it)."""
    spec = RunSpec(**{**spec_dict, "overrides": tuple(spec_dict["overrides"])})
    out = Path(out_dir)
    record = run_one(spec, out / "work" / spec.key)
    atomic_write_text(_result_path(out, spec), json.dumps(record, sort_keys=True, default=float))
    return record


def load_results(out_dir: str | os.PathLike, specs: Iterable[RunSpec] | None = None) -> list[dict]:
    """Result records stored under ``out_dir`` (for ``specs`` only, in their order, when
    given; specs without a result are skipped)."""
    out = Path(out_dir)
    if specs is None:
        paths = sorted((out / "runs").glob("*.json"))
    else:
        paths = [p for p in (_result_path(out, s) for s in specs) if p.is_file()]
    return [json.loads(p.read_text()) for p in paths]


def run_sweep(specs: Sequence[RunSpec], out_dir: str | os.PathLike, backend: str = "process",
              workers: int | None = None, progress: bool | None = None) -> dict:
    """Run every spec that has no stored result yet.

    Returns ``{"computed": [keys run now], "skipped": [keys found stored],
    "results": [records in spec order]}``.
    """
    if backend not in BACKENDS:
        raise SweepError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise SweepError("the sweep lists the same run twice")
    out = Path(out_dir)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    pending = [s for s in specs if not _result_path(out, s).is_file()]
    skipped = [s.key for s in specs if _result_path(out, s).is_file()]
    payloads = [{**asdict(s), "overrides": list(s.overrides)} for s in pending]
    from tqdm import tqdm

    bar = tqdm(total=len(pending), desc="runs", disable=None if progress is None else not progress)
    if backend == "serial" or not pending:
        for payload in payloads:
            _execute(payload, str(out))
            bar.update()
    elif backend == "process":
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            futures = [pool.submit(_execute, payload, str(out)) for payload in payloads]
            for future in as_completed(futures):
                future.result()
                bar.update()
    else:
        _run_on_ray(payloads, str(out), workers, bar)
    bar.close()
    return {"computed": [s.key for s in pending], "skipped": skipped,
            "results": load_results(out, specs)}


def _run_on_ray(payloads: list[dict], out_dir: str, workers: int | None, bar) -> None:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise SweepError("the ray backend needs the optional extra: pip install "
                         "'camp-mujoco[ray]'") from exc
    started_here = not ray.is_initialized()
    if started_here:
        if os.environ.get("RAY_ADDRESS"):
            ray.init(address=os.environ["RAY_ADDRESS"])
        else:
            ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False)
    try:
        remote = ray.remote(_execute)
        refs = [remote.remote(payload, out_dir) for payload in payloads]
        while refs:
            done, refs = ray.wait(refs, num_returns=1)
            ray.get(done)
            bar.update()
    finally:
        if started_here:
            ray.shutdown()
