"""``camp run``: the main job, value-aware Q-ODA against plain Q-ODA, grid Q-learning, A* and
the oracle, in one command.

On one scenario (default: the default one), in this order:

1. five runs through the sweep machinery (`run_sweep`, a local process pool; one result
   file per run under ``<out>/runs``, so an interrupted ``camp run`` resumes and a finished
   one is only re-reported): value-aware Q-ODA (the shipped ``voda`` config, the best
   learner of ``benchmarks/results/grid_vs_oda``), the thesis's plain Q-ODA (``oda``) and
   grid Q-learning (``grid``, its bounds spanning the hall), all on the kinematic env with
   their shipped number of episodes (or ``--episodes``), then evaluated greedily; A* and the
   oracle evaluated directly; all on the same fixed evaluation starts (the ``oda`` config's
   ``training.eval_starts`` / ``eval_seed``) and scored with the full reward;
2. the learned value-aware Q-ODA greedy policy for one episode in the MuJoCo env
   (``camp_mujoco/CampNavMujoco-v0``) from the first evaluation start, next to the same
   policy's kinematic rollout from that start: whether each reaches the goal, where each
   ends, how far apart;
3. the report in ``--out``: ``report.md`` (the table below, the MuJoCo comparison, the
   wall time), ``report.json`` (the same numbers), ``configs/<method>.json`` (the resolved
   training configs), ``trajectories.csv`` and ``rollout.json`` (the kinematic and MuJoCo
   rollouts, decision by decision), the figures ``trajectories.png`` (every method from
   the first three evaluation starts over the RSRP map, and the MuJoCo track),
   ``oda_codebook.png`` (the value-aware codevectors, Voronoi cells, greedy actions) and
   ``curves.png`` (greedy learning curves), and a video of the MuJoCo rollout,
   ``mujoco_rollout.webm`` (VP9; the follow camera beside the map, `VIDEO` settings: at
   most `VIDEO_DECISIONS` decisions) with its last frame as ``mujoco_rollout.png``.

Table columns, per method, over the evaluation starts: success rate; mean full-reward
return, and its IQM with a 95 % percentile-bootstrap CI over the starts (one training seed:
the interval is over starts, not seeds; ``camp benchmark`` does seeds); fraction of the
oracle's return (`camp_mujoco.experiments.metrics.fraction_of_oracle`: IQM over the starts /
the oracle's IQM over the same starts, when positive); path length
ratio (over the shortest collision-free path, successful episodes only); handovers; mean
serving RSRP; time below -100 dBm; K codevectors (the Q-table rows of a learner).

Bad input (an unknown scenario, a bad count, an out path that is a file) fails before
anything is run or written.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import shutil
import time
from pathlib import Path

import numpy as np

from camp_mujoco.cli.types import int_at_least
from camp_mujoco.experiments.sweep import RunSpec, SweepError

__all__ = ["QUICK", "METHOD_LABELS", "main_job_specs", "run_main_job", "add_run_parser",
           "cmd_run", "ROLLOUT_FIELDS"]

#: ``--quick``: a tiny budget for smoke tests (not for conclusions).
QUICK = {"episodes": 3, "eval_starts": 3, "mujoco_decisions": 5}
#: MuJoCo decisions of the main job's physics rollout: ~11 s at 18 decisions/s, and more
#: than five times the 25-36 decisions A* needs from the evaluation starts of the default
#: scenario, so a policy that reaches the goal at all does so well within it.
MUJOCO_DECISIONS = 200
#: Report label -> config or planner name.
METHOD_LABELS = {"value-aware Q-ODA": "voda", "Q-ODA": "oda", "grid Q-learning": "grid",
                 "A*": "astar", "oracle": "oracle"}
#: The learner the main job runs in MuJoCo and draws the codebook of.
PRIMARY = "value-aware Q-ODA"
ROLLOUT_FIELDS = ("backend", "decision", "time_s", "x_m", "y_m", "yaw_rad", "serving_cell",
                  "serving_rsrp_dbm", "handovers", "full_reward", "goal_reached", "collided")
_CONFIG_FILES = {"value-aware Q-ODA": "voda", "Q-ODA": "oda", "grid Q-learning": "grid"}
#: The main job's video of the MuJoCo rollout (`camp_mujoco.recording.video.write_video`): 2.5
#: frames per simulated second (every 20th 50 Hz tick, 7.5 frames per 3 s decision) played
#: 8x faster (20 frames/s), 800 x 300 px, the follow camera, encoded by
#: `fast_webm_encoder` (PyAV's real-time VP9 with the ``video`` extra, else OpenCV's VP8:
#: on this 2-core machine under load OpenCV's VP9 took ~250 ms a frame of this size, its
#: VP8 ~60 ms). `VIDEO_DECISIONS` bounds the clip for a policy that wanders.
VIDEO = {"fps": 2.5, "speed": 8.0, "size": (800, 300), "camera": "follow"}
VIDEO_DECISIONS = 80
VIDEO_FILE, VIDEO_STILL = "mujoco_rollout.webm", "mujoco_rollout.png"


def _fmt(value, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def _finite(value):
    return None if isinstance(value, float) and not math.isfinite(value) else value


# ---------------------------------------------------------------------------- specs
def default_episodes() -> int:
    """The main job's budget for every learner: the primary learner's shipped one."""
    from camp_mujoco.experiments.config import load_config

    return load_config(METHOD_LABELS[PRIMARY]).training.episodes


def main_job_specs(scenario: str, seed: int = 0, episodes: int | None = None,
                   eval_starts: int | None = None) -> dict[str, RunSpec]:
    """The four runs of the main job, by report label (see the module docstring)."""
    from camp_mujoco.experiments.benchmark import bounds_overrides
    from camp_mujoco.experiments.config import load_config

    shipped = load_config("oda").training
    n_starts = shipped.eval_starts if eval_starts is None else int(eval_starts)
    evaluation = [f"training.eval_starts={n_starts}", f"training.eval_seed={shipped.eval_seed}"]
    training = list(evaluation)
    if episodes is None:
        episodes = default_episodes()
    if episodes is not None:
        every = max(1, int(episodes) // 12)
        training += [f"training.episodes={int(episodes)}", f"training.eval_every={every}",
                     f"training.checkpoint_every={every}"]
    return {
        PRIMARY: RunSpec("voda", scenario, seed, tuple(training), PRIMARY),
        "Q-ODA": RunSpec("oda", scenario, seed, tuple(training), "Q-ODA"),
        "grid Q-learning": RunSpec("grid", scenario, seed,
                                   tuple(training + bounds_overrides("grid", scenario)),
                                   "grid Q-learning"),
        "A*": RunSpec("astar", scenario, 0, tuple(evaluation), "A*"),
        "oracle": RunSpec("oracle", scenario, 0, tuple(evaluation), "oracle"),
    }


# ---------------------------------------------------------------------------- table
def _table_rows(records: dict[str, dict]) -> list[dict]:
    from camp_mujoco.experiments.metrics import fraction_of_oracle, iqm, iqm_ci

    oracle_iqm = iqm(np.array([p["full_return"] for p in records["oracle"]["per_start"]], float))
    rows = []
    for label, record in records.items():
        s = record["summary"]
        returns = np.array([p["full_return"] for p in record["per_start"]], float)
        point, low, high = iqm_ci(returns)
        rows.append({
            "method": label,
            "episodes": record.get("episodes"),
            "success_rate": s["success_rate"],
            "mean_full_return": s["mean_full_return"],
            "iqm_full_return": point, "iqm_ci_low": low, "iqm_ci_high": high,
            "fraction_of_oracle": fraction_of_oracle(point, oracle_iqm),
            "path_length_ratio": s["mean_relative_path_length"],
            "mean_handovers": s["mean_handovers"],
            "mean_rsrp_dbm": s["mean_rsrp_dbm"],
            "mean_time_below_poor_s": s["mean_time_below_poor_s"],
            "K": record.get("K"),
        })
    return rows


def _markdown_table(rows: list[dict]) -> list[str]:
    lines = ["| method | episodes | success | mean full return | IQM [95 % CI] | fraction of "
             "oracle | path length ratio | handovers | mean RSRP [dBm] | time < -100 dBm [s] "
             "| K |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['method']} | {r['episodes'] if r['episodes'] is not None else '-'} | "
            f"{r['success_rate']:.2f} | {_fmt(r['mean_full_return'])} | "
            f"{_fmt(r['iqm_full_return'])} [{_fmt(r['iqm_ci_low'])}, {_fmt(r['iqm_ci_high'])}] | "
            f"{_fmt(r['fraction_of_oracle'], 2)} | {_fmt(r['path_length_ratio'], 2)} | "
            f"{_fmt(r['mean_handovers'], 2)} | {_fmt(r['mean_rsrp_dbm'])} | "
            f"{_fmt(r['mean_time_below_poor_s'])} | "
            f"{r['K'] if r['K'] is not None else '-'} |")
    return lines


# ---------------------------------------------------------------------------- rollouts
def _rollout_rows(backend: str, start, infos: list[dict]) -> list[dict]:
    rows = [{"backend": backend, "decision": 0, "time_s": 0.0, "x_m": start[0], "y_m": start[1],
             "yaw_rad": start[2], "serving_cell": "", "serving_rsrp_dbm": "", "handovers": 0,
             "full_reward": 0.0, "goal_reached": False, "collided": False}]
    for i, info in enumerate(infos, 1):
        x, y, yaw = info["pose"]
        rows.append({
            "backend": backend, "decision": i, "time_s": info["time_s"], "x_m": x, "y_m": y,
            "yaw_rad": yaw, "serving_cell": info["serving_cell"],
            "serving_rsrp_dbm": info["serving_rsrp_dbm"], "handovers": info["handover_count"],
            "full_reward": info["reward_delay"] + info["reward_signal"] + info["reward_handover"],
            "goal_reached": bool(info["is_success"]), "collided": bool(info["collided"]),
        })
    return rows


def _compare_rollouts(config, agent, start, shortest_m: float, mujoco_decisions: int | None,
                      mujoco: bool, progress: bool | None) -> dict:
    """The primary learner's greedy policy from ``start`` on the kinematic env and
    (optionally) MuJoCo."""
    import gymnasium as gym
    from tqdm.auto import tqdm

    from camp_mujoco.envs import MAX_EPISODE_STEPS
    from camp_mujoco.experiments.evaluation import run_episode, thin_trajectory
    from camp_mujoco.experiments.metrics import episode_metrics

    out = {"start": list(start), "backends": {}}
    backends = [("kinematic", "camp_mujoco/CampNav-v0", None)]
    if mujoco:
        backends.append(("mujoco", "camp_mujoco/CampNavMujoco-v0", mujoco_decisions))
    for backend, env_id, cap in backends:
        t0 = time.perf_counter()
        env = gym.make(env_id, **config.env.make_kwargs())
        total = min(cap or MAX_EPISODE_STEPS, MAX_EPISODE_STEPS)
        bar = tqdm(total=total, desc=f"{PRIMARY} on {backend}", unit="dec", leave=False,
                   disable=(backend == "kinematic") or (None if progress is None else not progress))

        def policy(obs, _bar=bar):
            _bar.update()
            return agent.greedy_action(obs)

        infos, trail = run_episode(env, policy, start, max_steps=cap)
        bar.close()
        env.close()
        m = episode_metrics(infos, shortest_length_m=shortest_m)
        out["backends"][backend] = {
            "env_id": env_id, "max_decisions": cap, "metrics": m.as_dict(),
            "reached_goal": m.success, "end_pose": list(infos[-1]["pose"]),
            "wall_s": time.perf_counter() - t0,
            "rows": _rollout_rows(backend, start, infos),
            "trail_xy": thin_trajectory(trail).round(4).tolist(),
        }
    if mujoco:
        kin, mj = out["backends"]["kinematic"], out["backends"]["mujoco"]
        n = min(len(kin["rows"]), len(mj["rows"]))
        deviation = [math.hypot(kin["rows"][i]["x_m"] - mj["rows"][i]["x_m"],
                                kin["rows"][i]["y_m"] - mj["rows"][i]["y_m"]) for i in range(n)]
        out["compare"] = {
            "common_decisions": n - 1,
            "end_distance_m": math.hypot(kin["end_pose"][0] - mj["end_pose"][0],
                                         kin["end_pose"][1] - mj["end_pose"][1]),
            "deviation_at_common_end_m": deviation[-1],
            "max_deviation_m": max(deviation),
        }
    return out


def _write_rollouts(out: Path, rollout: dict) -> None:
    from camp_mujoco.files.atomic import atomic_write_text

    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=ROLLOUT_FIELDS, lineterminator="\n")
    writer.writeheader()
    for backend in rollout["backends"].values():
        writer.writerows(backend["rows"])
    atomic_write_text(out / "trajectories.csv", buf.getvalue())
    doc = {k: v for k, v in rollout.items() if k != "backends"}
    doc["backends"] = {name: {k: _finite_tree(v) for k, v in b.items() if k != "rows"}
                       for name, b in rollout["backends"].items()}
    atomic_write_text(out / "rollout.json", json.dumps(_finite_tree(doc), indent=1) + "\n")


def _finite_tree(obj):
    if isinstance(obj, dict):
        return {k: _finite_tree(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_tree(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return _finite(float(obj))
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


# ---------------------------------------------------------------------------- figures
def _video(out: Path, config, agent, start, max_decisions: int, progress: bool | None) -> dict:
    """Roll the primary learner's greedy policy out in MuJoCo from ``start`` again (the
    same deterministic episode as the comparison, at most ``max_decisions`` decisions) and
    write it as `VIDEO_FILE`, its last frame as `VIDEO_STILL`; returns `write_video`'s
    summary."""
    import gymnasium as gym

    from camp_mujoco.recording.video import fast_webm_encoder, write_video

    env = gym.make("camp_mujoco/CampNavMujoco-v0", **config.env.make_kwargs())
    try:
        return write_video(out / VIDEO_FILE, env, agent.greedy_action, start=start,
                           max_decisions=max_decisions, fps=VIDEO["fps"], speed=VIDEO["speed"],
                           size=VIDEO["size"], camera=VIDEO["camera"],
                           encoder=fast_webm_encoder(), progress=progress,
                           still=out / VIDEO_STILL)
    finally:
        env.close()


# ---------------------------------------------------------------------------- the job
def run_main_job(scenario: str = "default", out: str | os.PathLike = "camp_results",
                 episodes: int | None = None, seed: int = 0, mujoco: bool = True,
                 quick: bool = False, workers: int | None = None,
                 mujoco_decisions: int | None = None, figures: bool = True,
                 video: bool = True, progress: bool | None = None,
                 command: str = "camp run") -> dict:
    """The main job (module docstring); returns the report document (``report.json``)."""
    from camp_mujoco.experiments.provenance import machine_line
    from camp_mujoco.experiments.evaluation import shortest_length_m
    from camp_mujoco.experiments.figures import main_job_figures
    from camp_mujoco.experiments.sweep import check_specs, learner_config, run_sweep
    from camp_mujoco.experiments.training import load_checkpoint
    from camp_mujoco.files.atomic import atomic_write_text
    from camp_mujoco.scenario import DEFAULT_SCENARIO, load_scenario

    t_start = time.perf_counter()
    # -- validate everything before anything runs or is written
    for name, value in (("--episodes", episodes), ("--workers", workers),
                        ("--mujoco-decisions", mujoco_decisions)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise SweepError(f"{name} {value!r}: must be an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"--seed {seed!r}: must be an integer >= 0")
    scenario = DEFAULT_SCENARIO if scenario == "default" else str(scenario)
    scene = load_scenario(scenario)  # ScenarioError names an unknown or malformed one
    if quick:
        episodes = QUICK["episodes"] if episodes is None else episodes
        mujoco_decisions = QUICK["mujoco_decisions"] if mujoco_decisions is None else mujoco_decisions
    elif mujoco_decisions is None:
        mujoco_decisions = MUJOCO_DECISIONS
    specs = main_job_specs(scenario, seed, episodes, QUICK["eval_starts"] if quick else None)
    check_specs(specs.values())
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: exists and is not a directory")

    # -- 1. the four runs
    budget = ("quick budget" if quick else
              f"{episodes if episodes is not None else default_episodes()} episodes each")
    print(f"camp run: scenario '{scene.name}', {PRIMARY}, Q-ODA and grid Q-learning ({budget}, seed {seed}), "
          f"A* and the oracle -> {out}")
    t0 = time.perf_counter()
    ordered = [specs[k] for k in ("Q-ODA", "oracle", PRIMARY, "grid Q-learning", "A*")]  # longest first
    sweep = run_sweep(ordered, out, backend="process", workers=workers, progress=progress,
                      run_progress=progress)
    sweep_s = time.perf_counter() - t0
    by_key = {r["key"]: r for r in sweep["results"]}
    records = {label: by_key[spec.key] for label, spec in specs.items()}
    starts = [tuple(p["start"]) for p in records[PRIMARY]["per_start"]]
    for label, record in records.items():  # the same starts for every method
        if [tuple(p["start"]) for p in record["per_start"]] != starts:
            raise SweepError(f"{label}: evaluated on other starts than {PRIMARY}")
    print(f"  {len(sweep['computed'])} runs computed, {len(sweep['skipped'])} reused "
          f"({sweep_s:.0f} s)")

    # -- 2. the primary learner in MuJoCo next to its kinematic rollout
    oda_spec = specs[PRIMARY]
    config = learner_config(oda_spec)
    agent, _ = load_checkpoint(out / "work" / oda_spec.key / "agent.npz")
    t0 = time.perf_counter()
    if mujoco:
        print(f"  {PRIMARY} greedy policy in MuJoCo from the first evaluation start ...")
    rollout = _compare_rollouts(config, agent, starts[0], shortest_length_m(scene.layout, starts[0]),
                                mujoco_decisions, mujoco, progress)
    rollout_s = time.perf_counter() - t0

    # -- 3. the report
    (out / "configs").mkdir(parents=True, exist_ok=True)
    for label, name in _CONFIG_FILES.items():
        shutil.copyfile(out / "work" / specs[label].key / "config.json",
                        out / "configs" / f"{name}.json")
    _write_rollouts(out, rollout)
    t0 = time.perf_counter()
    written = (main_job_figures(out, scene.name, specs, agent, rollout, PRIMARY,
                                learners=(PRIMARY, "Q-ODA", "grid Q-learning"),
                                planners=("A*", "oracle")) if figures else [])
    figures_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    clip = None
    if video and mujoco:
        print(f"  video of the MuJoCo rollout -> {out / VIDEO_FILE} ...")
        clip = _video(out, config, agent, starts[0], min(mujoco_decisions, VIDEO_DECISIONS),
                      progress)
        clip = {k: clip[k] for k in ("frames", "fps", "speed", "playback_fps", "size",
                                     "camera", "encoder", "decisions", "bytes", "sim_time_s")}
        clip.update(file=VIDEO_FILE, still=VIDEO_STILL)
    video_s = time.perf_counter() - t0
    rows = _table_rows(records)
    wall_s = time.perf_counter() - t_start
    doc = {
        "command": command, "scenario": scene.name, "scenario_file": str(scene.path),
        "seed": seed, "quick": quick, "eval_starts": [list(s) for s in starts],
        "runs": {label: spec.key for label, spec in specs.items()},
        "computed": sweep["computed"], "reused": sweep["skipped"],
        "rows": rows, "rollout": {k: v for k, v in rollout.items() if k != "backends"},
        "rollout_backends": {name: {k: v for k, v in b.items() if k not in ("rows", "trail_xy")}
                             for name, b in rollout["backends"].items()},
        "figures": [p.name for p in written], "video": clip,
        "wall_s": {"total": wall_s, "runs": sweep_s, "rollouts": rollout_s, "figures": figures_s,
                   "video": video_s},
        "machine": machine_line(), "cores": os.cpu_count(),
    }
    doc = _finite_tree(doc)
    atomic_write_text(out / "report.json", json.dumps(doc, indent=1) + "\n")
    atomic_write_text(out / "report.md", _markdown(doc, records, written))
    print("\n".join(_markdown_table(rows)))
    print(_rollout_sentence(doc))
    print(f"wrote {out / 'report.md'} in {wall_s:.0f} s")
    return doc


def _rollout_sentence(doc: dict) -> str:
    b = doc["rollout_backends"]
    kin = b["kinematic"]
    start = ", ".join(f"{v:.2f}" for v in doc["rollout"]["start"])
    text = (f"{PRIMARY} from the first evaluation start ({start}): "
            f"kinematic {'reaches the goal' if kin['reached_goal'] else 'does not reach the goal'} "
            f"in {kin['metrics']['decisions']} decisions, ending at "
            f"({kin['end_pose'][0]:.2f}, {kin['end_pose'][1]:.2f}) m")
    if "mujoco" not in b:
        return text + "; MuJoCo run skipped (--no-mujoco)."
    mj, cmp_ = b["mujoco"], doc["rollout"]["compare"]
    cap = f" (capped at {mj['max_decisions']} decisions)" if mj["max_decisions"] else ""
    return (text + f"; MuJoCo {'reaches the goal' if mj['reached_goal'] else 'does not reach the goal'} "
            f"in {mj['metrics']['decisions']} decisions{cap}, ending at "
            f"({mj['end_pose'][0]:.2f}, {mj['end_pose'][1]:.2f}) m, {cmp_['end_distance_m']:.2f} m "
            f"from the kinematic end (after {cmp_['common_decisions']} common decisions the two "
            f"are {cmp_['deviation_at_common_end_m']:.2f} m apart, at most "
            f"{cmp_['max_deviation_m']:.2f} m).")


def _video_lines(clip: dict | None) -> list[str]:
    if clip is None:
        return ["No video (--no-video or --no-mujoco).", ""]
    return [f"Video: [`{clip['file']}`]({clip['file']}) ({clip['decisions']} decisions, "
            f"{clip['sim_time_s']:.0f} s simulated, {clip['frames']} frames "
            f"{clip['size'][0]}x{clip['size'][1]} at {clip['playback_fps']:g} frames/s, "
            f"{clip['speed']:g}x; {clip['encoder']}, {clip['bytes'] / 1e6:.2f} MB); its last "
            "frame:", "", f"![MuJoCo rollout, last frame]({clip['still']})", ""]


def _markdown(doc: dict, records: dict, figures: list[Path]) -> str:
    rows = doc["rows"]
    n = len(doc["eval_starts"])
    w = doc["wall_s"]
    lines = [
        f"# camp run: {PRIMARY} vs Q-ODA, grid Q-learning, A* and the oracle on "
        f"'{doc['scenario']}'", "",
        f"Command: `{doc['command']}`"
        + (" (quick budget: a smoke test, not a result)" if doc["quick"] else ""), "",
        f"Machine: {doc['machine']}.", "",
        f"Wall time: {w['total']:.0f} s ({w['runs']:.0f} s for the runs, {len(doc['computed'])} "
        f"computed and {len(doc['reused'])} reused; {w['rollouts']:.0f} s for the {PRIMARY} "
        f"rollouts; {w['figures']:.0f} s for the figures; {w['video']:.0f} s for the video).",
        "",
        f"Learners trained on the kinematic env (training seed {doc['seed']}); every method "
        f"evaluated greedily on the same {n} fixed evaluation starts and scored with the full "
        "reward (all terms weighted 1). IQM and its 95 % percentile-bootstrap CI are over the "
        "starts; fraction of oracle = IQM return / the oracle's IQM return over the same "
        "starts (when positive); "
        "path length ratio over the shortest collision-free path, successful episodes only; "
        "handovers, RSRP and time below -100 dBm are means over the starts.", "",
        *_markdown_table(rows), "",
        f"## {PRIMARY} in MuJoCo", "",
        _rollout_sentence(doc), "",
        "Decision-by-decision poses of both rollouts: `trajectories.csv`; metrics and the "
        "per-tick tracks: `rollout.json`.", "",
        *_video_lines(doc.get("video")),
        "## Files", "",
        "- `report.json`: the numbers above; `configs/voda.json`, `configs/oda.json`, "
        "`configs/grid.json`: the resolved training configs",
        "- `runs/<key>.json`: one result record per run (per-start metrics); `work/<key>/`: "
        "checkpoints, agent, learning curve, evaluation trajectories",
    ]
    for label, key in doc["runs"].items():
        lines.append(f"  - {label}: `{key}`")
    if figures:
        lines += ["", "## Figures", ""]
        for path in figures:
            lines.append(f"![{path.stem}]({path.name})")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- CLI
_positive_int, _nonnegative_int = int_at_least(1), int_at_least(0)


def add_run_parser(commands, func=None) -> argparse.ArgumentParser:
    p = commands.add_parser(
        "run", help="the main job: train value-aware Q-ODA, Q-ODA and grid Q-learning, compare "
                    "with A* and the oracle, run value-aware Q-ODA in MuJoCo, write a report",
        description="Train value-aware Q-ODA (config 'voda'), plain Q-ODA (config 'oda') and "
                    "grid Q-learning (config 'grid') on the kinematic env, evaluate them, A* and "
                    "the oracle on the same fixed starts with the full reward, run the learned "
                    "value-aware Q-ODA policy for one episode in the "
                    "MuJoCo env from the first start, and write report.md (table, MuJoCo "
                    "comparison, wall time), report.json, the resolved configs, the rollouts "
                    "(trajectories.csv, rollout.json), three figures (PNG) and a video of the "
                    "MuJoCo rollout (mujoco_rollout.webm) into --out. "
                    "Runs are stored under --out/runs: re-running resumes and reuses them.")
    p.add_argument("--scenario", default="default", metavar="NAME|PATH",
                   help="shipped scenario name or path to a TOML file (default: %(default)s, "
                        "i.e. thesis)")
    p.add_argument("--out", default="camp_results", metavar="DIR",
                   help="output directory, created if missing (default: %(default)s)")
    p.add_argument("--episodes", type=_positive_int, default=None, metavar="N",
                   help="training episodes of every learner (default: the voda config's "
                        "budget, 500, for all three)")
    p.add_argument("--seed", type=_nonnegative_int, default=0, metavar="S",
                   help="training seed of the learners; the evaluation starts stay fixed "
                        "(default: %(default)s)")
    p.add_argument("--no-mujoco", dest="mujoco", action="store_false",
                   help="skip the MuJoCo rollout")
    p.add_argument("--mujoco-decisions", type=_positive_int, default=None, metavar="N",
                   help="stop the MuJoCo episode after N decisions, about 18 per second "
                        f"(default: {MUJOCO_DECISIONS}, or the episode's end if sooner)")
    p.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                   help="parallel runs in the process pool (default: the number of cores)")
    p.add_argument("--quick", action="store_true",
                   help=f"tiny budget for smoke tests: {QUICK['episodes']} episodes, "
                        f"{QUICK['eval_starts']} evaluation starts, {QUICK['mujoco_decisions']} "
                        "MuJoCo decisions (the oracle is still solved, ~20 s)")
    p.add_argument("--no-figures", dest="figures", action="store_false",
                   help="no figures")
    p.add_argument("--no-video", dest="video", action="store_false",
                   help=f"no video of the MuJoCo rollout ({VIDEO_FILE})")
    p.add_argument("--no-progress", dest="progress", action="store_false", default=None,
                   help="no progress bars")
    p.set_defaults(func=func or cmd_run)
    return p


def _command_line(args) -> str:
    parts = ["camp run", "--scenario", str(args.scenario), "--out", str(args.out)]
    if args.episodes is not None:
        parts += ["--episodes", str(args.episodes)]
    parts += ["--seed", str(args.seed)]
    if not args.mujoco:
        parts.append("--no-mujoco")
    if args.mujoco_decisions is not None:
        parts += ["--mujoco-decisions", str(args.mujoco_decisions)]
    if args.quick:
        parts.append("--quick")
    if not args.video:
        parts.append("--no-video")
    return " ".join(parts)


def cmd_run(args) -> int:
    from camp_mujoco.files.atomic import check_output_dir

    check_output_dir(args.out)
    run_main_job(scenario=args.scenario, out=args.out, episodes=args.episodes, seed=args.seed,
                 mujoco=args.mujoco, quick=args.quick, workers=args.workers,
                 mujoco_decisions=args.mujoco_decisions, figures=args.figures,
                 video=args.video, progress=args.progress, command=_command_line(args))
    return 0
