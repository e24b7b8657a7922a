"""Sweeps: many independent runs, stored one result file per run, resumable.

A run is a `RunSpec` (method, scenario, seed, config overrides, and for a learner the
number of parallel training episodes ``n_envs``: 1 is the per-sample loop
`training.train`, N > 1 the batched loop `batched_training.train_batched` on N robots of
the native vector env, which learns differently, so N is part of the run's key and a
batched run never reuses a per-sample result or the reverse). `run_one(spec, work_dir)`
is a pure function of the spec (training is seeded, evaluation starts are fixed), so a
sweep can execute runs in any order, on any worker, and an interrupted sweep picks up
where it stopped: `run_sweep` stores each result as ``<out>/runs/<key>.json`` (atomically,
as soon as the run ends), where ``key`` is a hash of the spec and of the content of its
config file and of the content of its scenario file, and skips every spec whose result file
exists (editing a config or a scenario therefore gives new runs, not stale results).

Methods: a shipped or user training config (``"grid"``, ``"svq"``, ``"som"``, ``"oda"`` or
a TOML path; the agent is trained, then evaluated greedily), a map-aware planner
(``"astar"``, ``"oracle"``; evaluated directly), or a deep-RL baseline (``"dqn"``,
``"ppo"``, ``"maskable_ppo"``; `camp_mujoco.experiments.deep_rl`, optional extra ``sb3``). Every method is evaluated on the same
starts (``training.eval_starts`` / ``training.eval_seed`` of the spec's config; for
planners `PLANNER_EVAL`) and scored with the full reward.

Backends: ``"serial"`` (in this process), ``"process"`` (a local process pool, the default)
and ``"ray"`` (optional extra; connects to ``RAY_ADDRESS`` when it is set).

Bad input fails before any run starts and before anything is written: `run_sweep` first
checks every spec (`check_specs`: the method exists, the scenario loads, the config with the
spec's overrides validates), raising `SweepError`, ``ScenarioError`` or ``ConfigError``
(all ValueErrors naming the offending method, file or field). A run that fails while it
executes (e.g. an unreadable checkpoint in its work directory) stops the sweep with that
error; no result file is written for it (finished runs keep theirs, complete).

Besides the record, each run leaves its evaluation trajectories in
``<work_dir>/final_trajectories.npz`` (see `camp_mujoco.experiments.evaluation`), so that
figures need not roll the policies out again (nor solve the oracle again).
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

from camp_mujoco.files.atomic import atomic_write_text
from camp_mujoco.planners.policy import PLANNERS, planner_policy

__all__ = ["PLANNERS", "DEEP_RL_METHODS", "PLANNER_EVAL", "BACKENDS", "RunSpec", "SweepError", "check_specs",
           "learner_config", "planner_policy", "run_one", "run_sweep", "load_results",
           "result_path", "process_pool"]

#: Deep-RL baselines (`camp_mujoco.experiments.deep_rl`; needs the ``sb3`` extra).
DEEP_RL_METHODS = ("dqn", "ppo", "maskable_ppo")
#: Evaluation starts of planner runs, matching the shipped training configs.
PLANNER_EVAL = {"eval_starts": 10, "eval_seed": 12345}
BACKENDS = ("serial", "process", "ray")


class SweepError(ValueError):
    """A sweep specification is invalid (unknown method, bad override or backend), or a stored
    result file is unreadable."""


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
        n_envs: a learner's training path: 1 the per-sample loop, N > 1 batched training
            on N parallel episodes (`camp_mujoco.experiments.batched_training`; kinematic
            env, no local sensing). Part of the key when > 1 (so every key of a run with
            ``n_envs = 1`` is what it was before the field existed). Planners and deep-RL
            baselines take only 1.
    """

    method: str
    scenario: str
    seed: int = 0
    overrides: tuple[str, ...] = ()
    label: str = ""
    n_envs: int = 1

    @property
    def key(self) -> str:
        """Stable identifier of the run: 16 hex digits of SHA-256 of the spec's JSON with the
        scenario replaced by its content hash (`scenario_digest`) and, for a learner, of its
        config file's content (`config_digest`), so that an edited scenario or a retuned
        config gives new runs instead of reusing results stored with the old one (and a
        moved or renamed scenario file reuses them)."""
        from camp_mujoco.scenario import ScenarioError, scenario_digest

        payload = asdict(self)
        if payload["n_envs"] == 1:  # the per-sample path: keys as before n_envs existed
            del payload["n_envs"]
        try:
            payload["scenario"] = scenario_digest(self.scenario)
        except (ScenarioError, OSError):  # check_specs reports it before any use
            pass
        if self.method not in PLANNERS + DEEP_RL_METHODS:
            from camp_mujoco.experiments.config import ConfigError, config_digest

            try:
                payload["config_digest"] = config_digest(self.method)
            except ConfigError:  # not a config: check_specs reports it before any use
                pass
        text = json.dumps(payload, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def name(self) -> str:
        return self.label or self.method


def run_one(spec: RunSpec, work_dir: str | os.PathLike, progress: bool | None = False,
            position: int | None = None) -> dict:
    """Execute one run and return its result record (spec, summary, per-start metrics,
    final K and episodes for learners, wall time). Training artefacts and the evaluation
    trajectories go to ``work_dir``. A learner trains with `train` (``spec.n_envs == 1``)
    or `train_batched` on ``spec.n_envs`` robots. ``progress``/``position``: the training
    bar (see `train`)."""
    import gymnasium as gym

    from camp_mujoco.experiments.evaluation import (TRAJECTORIES, evaluate, evaluation_starts,
                                                    save_trajectories, summarize)
    from camp_mujoco.experiments.training import train

    start = time.perf_counter()
    record = {"key": spec.key, **asdict(spec), "overrides": list(spec.overrides)}
    if spec.method in DEEP_RL_METHODS:
        from camp_mujoco.experiments.deep_rl import run_deep_rl

        record.update(run_deep_rl(spec, work_dir))
    elif spec.method in PLANNERS:
        kwargs, evaluation = _planner_options(spec)
        env = gym.make("camp_mujoco/CampNav-v0", scenario=spec.scenario, **kwargs)
        policy = planner_policy(spec.method, env)
        starts = evaluation_starts(env, evaluation["eval_starts"], evaluation["eval_seed"])
        metrics, trajectories = evaluate(policy, env, starts, return_trajectories=True)
        env.close()
        Path(work_dir).mkdir(parents=True, exist_ok=True)
        save_trajectories(Path(work_dir) / TRAJECTORIES, starts, trajectories)
        record["summary"] = summarize(metrics)
        record["per_start"] = [{"start": list(s), **m.as_dict()} for s, m in zip(starts, metrics)]
    else:
        config = learner_config(spec)
        if spec.n_envs == 1:
            final = train(config, Path(work_dir), resume=True, progress=progress,
                          desc=spec.name, position=position)
        else:
            from camp_mujoco.experiments.batched_training import train_batched

            final = train_batched(config, Path(work_dir), spec.n_envs, resume=True,
                                  progress=progress, desc=f"{spec.name} x{spec.n_envs}",
                                  position=position)
        record["summary"] = final["summary"]
        record["per_start"] = final["per_start"]
        record["K"] = final["K"]
        record["episodes"] = final["episodes"]
    record["wall_s"] = time.perf_counter() - start
    return record


def _planner_options(spec: RunSpec) -> tuple[dict, dict]:
    """(env kwargs, evaluation starts) of a planner run from its overrides."""
    kwargs, evaluation = {}, dict(PLANNER_EVAL)
    for item in spec.overrides:  # planners take the reward and the evaluation starts
        name, _, value = item.partition("=")
        name = name.strip()
        if name not in ("env.reward_weights", "training.eval_starts", "training.eval_seed"):
            raise SweepError(f"planner {spec.method!r}: takes env.reward_weights, "
                             f"training.eval_starts and training.eval_seed overrides only, "
                             f"got {item!r}")
        try:
            if name == "env.reward_weights":
                weights = tuple(float(w) for w in json.loads(value))
                if len(weights) != 3:
                    raise ValueError("need [delay, signal, handover]")
                kwargs["reward_weights"] = weights
            else:
                number = int(value)
                if number < (1 if name == "training.eval_starts" else 0):
                    raise ValueError("out of range")
                evaluation[name.split(".")[1]] = number
        except (TypeError, ValueError) as exc:
            raise SweepError(f"planner {spec.method!r}: bad override {item!r} ({exc})") from None
    return kwargs, evaluation


def _learner_overrides(spec: RunSpec) -> list[str]:
    return list(spec.overrides) + [f'env.scenario="{spec.scenario}"', f"training.seed={spec.seed}"]


def learner_config(spec: RunSpec):
    """The validated `RunConfig` a learner spec trains with (its config, its overrides, its
    scenario and seed); raises ``ConfigError`` naming a bad key or value."""
    from camp_mujoco.experiments.config import load_config

    if spec.method in PLANNERS:
        raise SweepError(f"{spec.method!r} is a planner; it has no training config")
    return load_config(spec.method, _learner_overrides(spec))


def _known_methods() -> str:
    from camp_mujoco.experiments.config import list_configs

    return (f"a planner ({', '.join(PLANNERS)}), a deep-RL baseline "
            f"({', '.join(DEEP_RL_METHODS)}), a shipped config ({', '.join(list_configs())}) "
            "or a path to a config .toml file")


def check_specs(specs: Iterable[RunSpec]) -> None:
    """Validate every spec without running it: method, seed, scenario and resolved config.

    Raises `SweepError` (unknown method, bad seed or ``n_envs``, bad planner override,
    ``n_envs > 1`` for a planner or deep-RL baseline), ``ScenarioError`` (unknown or
    malformed scenario) or ``ConfigError`` (unknown key or bad value in the config or an
    override; with ``n_envs > 1``, a config that batched training does not take, see
    `batched_training.check_batched_config`), each naming what is wrong. Specs that differ
    only in their seed are checked once.
    """
    from camp_mujoco.experiments.config import list_configs, load_config
    from camp_mujoco.scenario import load_scenario

    seen_scenarios, seen_configs = set(), set()
    configs = set(list_configs())
    for spec in specs:
        if not isinstance(spec.method, str) or not spec.method:
            raise SweepError(f"run {spec.name!r}: method {spec.method!r}; use {_known_methods()}")
        if isinstance(spec.seed, bool) or not isinstance(spec.seed, int) or spec.seed < 0:
            raise SweepError(f"run {spec.name!r}: seed {spec.seed!r} must be an integer >= 0")
        if isinstance(spec.n_envs, bool) or not isinstance(spec.n_envs, int) or spec.n_envs < 1:
            raise SweepError(f"run {spec.name!r}: n_envs {spec.n_envs!r} must be an integer >= 1")
        if spec.n_envs > 1 and spec.method in PLANNERS + DEEP_RL_METHODS:
            raise SweepError(f"run {spec.name!r}: n_envs = {spec.n_envs}, but batched training "
                             "is for the Q-learners; planners and deep-RL baselines take "
                             "n_envs = 1")
        if spec.scenario not in seen_scenarios:
            load_scenario(spec.scenario)
            seen_scenarios.add(spec.scenario)
        if spec.method in PLANNERS:
            _planner_options(spec)
            continue
        if spec.method in DEEP_RL_METHODS:
            from camp_mujoco.experiments.deep_rl import deep_rl_options

            deep_rl_options(spec.method, spec.overrides)  # DeepRLError names a bad override
            continue
        is_path = spec.method.endswith(".toml") or os.sep in spec.method
        if not is_path and spec.method not in configs:
            raise SweepError(f"unknown method {spec.method!r}; use {_known_methods()}")
        if is_path and not Path(spec.method).is_file():
            raise SweepError(f"method {spec.method!r}: no such config file")
        check = (spec.method, spec.scenario, spec.overrides, spec.n_envs > 1)
        if check not in seen_configs:
            config = load_config(spec.method, _learner_overrides(spec))  # ConfigError names the field
            if spec.n_envs > 1:
                from camp_mujoco.experiments.batched_training import check_batched_config

                check_batched_config(config)
            seen_configs.add(check)


def result_path(out_dir: str | os.PathLike, spec: RunSpec) -> Path:
    """Where the result record of ``spec`` is stored under a sweep's ``out_dir``."""
    return Path(out_dir) / "runs" / f"{spec.key}.json"


def _execute(spec_dict: dict, out_dir: str, progress: bool | None = False,
             position: int | None = None) -> dict:
    """Worker entry point (module level so process pools can pickle it)."""
    spec = RunSpec(**{**spec_dict, "overrides": tuple(spec_dict["overrides"])})
    out = Path(out_dir)
    record = run_one(spec, out / "work" / spec.key, progress=progress, position=position)
    atomic_write_text(result_path(out, spec), json.dumps(record, sort_keys=True, default=float))
    return record


def load_results(out_dir: str | os.PathLike, specs: Iterable[RunSpec] | None = None) -> list[dict]:
    """Result records stored under ``out_dir`` (for ``specs`` only, in their order, when
    given; specs without a result are skipped)."""
    out = Path(out_dir)
    if specs is None:
        # pathlib's "*" also matches hidden names: skip in-flight temporary files
        paths = sorted(p for p in (out / "runs").glob("*.json") if not p.name.startswith("."))
    else:
        paths = [p for p in (result_path(out, s) for s in specs) if p.is_file()]
    records = []
    for path in paths:
        try:
            record = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise SweepError(f"{path}: unreadable result record ({exc}); delete it to "
                             "compute the run again") from None
        if not isinstance(record, dict) or record.get("key") != path.stem or "summary" not in record:
            raise SweepError(f"{path}: not a result record of this run; delete it to compute "
                             "the run again")
        problem = _record_problem(record)
        if problem:
            raise SweepError(f"{path}: tampered result record ({problem}); delete it to "
                             "compute the run again")
        records.append(record)
    return records


#: Entries of a result record the tables and figures read, with their JSON types.
_RECORD_FIELDS = {"key": str, "method": str, "scenario": str, "label": str, "seed": int,
                  "summary": dict}
_SUMMARY_FIELDS = ("success_rate", "mean_full_return", "mean_handovers", "mean_rsrp_dbm")


def _record_problem(record: dict) -> str | None:
    """What is missing or mistyped in a stored result record (None if nothing)."""
    for name, kind in _RECORD_FIELDS.items():
        value = record.get(name)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            return f"{name} = {value!r}, expected {kind.__name__}"
    for name in _SUMMARY_FIELDS:
        value = record["summary"].get(name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"summary.{name} = {value!r}, expected a number"
    n = record.get("n_envs", 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        return f"n_envs = {n!r}, expected an integer >= 1"
    k = record.get("K")
    if k is not None and (isinstance(k, bool) or not isinstance(k, (int, float))):
        return f"K = {k!r}, expected a number"
    return None


def run_sweep(specs: Sequence[RunSpec], out_dir: str | os.PathLike, backend: str = "process",
              workers: int | None = None, progress: bool | None = None,
              run_progress: bool | None = False) -> dict:
    """Run every spec that has no stored result yet.

    ``progress``: a bar over the runs (None: only on a terminal). ``run_progress``: also a
    training bar per learner run, one line each (serial and process backends; None: only
    on a terminal).

    Returns ``{"computed": [keys run now], "skipped": [keys found stored],
    "results": [records in spec order]}``. Every spec is validated (`check_specs`) before
    anything is run or written.
    """
    if backend not in BACKENDS:
        raise SweepError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise SweepError(f"workers {workers!r}: must be an integer >= 1")
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise SweepError("the sweep lists the same run twice")
    check_specs(specs)
    out = Path(out_dir)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    pending = [s for s in specs if not result_path(out, s).is_file()]
    skipped = [s.key for s in specs if result_path(out, s).is_file()]
    payloads = [{**asdict(s), "overrides": list(s.overrides)} for s in pending]
    from tqdm import tqdm

    bar = tqdm(total=len(pending), desc="runs", disable=None if progress is None else not progress,
               position=0)
    if backend == "serial" or not pending:
        for i, payload in enumerate(payloads):
            _execute(payload, str(out), run_progress, i + 1)
            bar.update()
    elif backend == "process":
        pool = process_pool(min(workers or os.cpu_count() or 1, len(payloads)))
        try:
            futures = [pool.submit(_execute, payload, str(out), run_progress, i + 1)
                       for i, payload in enumerate(payloads)]
            for future in as_completed(futures):
                future.result()
                bar.update()
        finally:  # on an error, do not start the runs still queued
            pool.shutdown(wait=True, cancel_futures=True)
    else:
        _run_on_ray(payloads, str(out), workers, bar)
    bar.close()
    return {"computed": [s.key for s in pending], "skipped": skipped,
            "results": load_results(out, specs)}


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A local pool of ``workers`` processes sharing tqdm's lock, whose workers exit when
    the process that made the pool dies (killed, even by SIGKILL): otherwise they would
    finish the queued runs for nobody and then wait forever for more."""
    from tqdm import tqdm

    return ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                               initargs=(tqdm.get_lock(), os.getpid()))


def _worker_init(lock, parent_pid: int) -> None:
    from tqdm import tqdm

    tqdm.set_lock(lock)
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True,
                     name="exit-with-parent").start()


def _exit_with_parent(parent_pid: int, poll_s: float = 0.5) -> None:
    """Poll the parent's pid; once this process is re-parented, end it at once (a run's
    result is written atomically at its end, so nothing half-written remains)."""
    while True:
        time.sleep(poll_s)
        if os.getppid() != parent_pid:
            os._exit(1)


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
            try:
                ray.get(done)
            except ray.exceptions.RayTaskError as exc:
                for ref in refs:  # do not start the runs still queued
                    ray.cancel(ref)
                cause = getattr(exc, "cause", None)
                if isinstance(cause, Exception):
                    raise cause from None  # the run's own error (e.g. CheckpointError)
                raise
            bar.update()
    finally:
        if started_here:
            ray.shutdown()
