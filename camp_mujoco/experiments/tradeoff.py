"""The communication trade-off: the oracle over a sweep of reward weights, with link metrics.

The CAMP reward (eq. 4.2) weighs progress and time (alpha = 1 here) against the signal term
(beta) and the handover term (gamma). Solving the oracle (`planners.oracle`, value iteration
on the radio map's MDP plus its exact two-step lookahead) for each (beta, gamma) of a sweep
and evaluating each route from the same fixed starts gives the best achievable trade-off
between travel time and link quality on a scenario: its Pareto front. Every route is scored
with the link metrics of `experiments.metrics` (mean RSRP, mean and 5th-percentile
throughput, time below -100 dBm, outage, handovers and their interruption) and, as
everywhere, the full reward.

One *point* is one (scenario, beta, gamma): a JSON record under ``<out>/runs/`` (written
atomically, keyed by the point, so an interrupted sweep resumes) with the per-start
metrics, their summary, the route's summed signal and handover terms, the time of the
solve and of the evaluation, and what the oracle's fortification chose (its own plan or
A*'s; the choice is made under the point's own weights). A* (network-blind) is stored once
per scenario as the reference. ``write_tables`` writes ``results.md`` / ``results.csv``
from the records; figures are in `experiments.tradeoff_figures` (matplotlib, optional).

Learners' points (`learner_points`) are read from ``camp benchmark`` output directories:
one point per (scenario, label, reward variant), the mean over seeds of the per-seed
means, with a 95 % bootstrap CI over seeds.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Collection, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camp_mujoco.files.atomic import atomic_write_text

__all__ = ["BETAS", "GAMMAS", "EVAL_SEED", "EVAL_STARTS", "TradeoffPoint", "weight_grid",
           "pareto_front", "mean_ci", "run_point", "run_astar", "run_tradeoff", "point_keys",
           "load_points", "order_points", "learner_points", "monotonicity", "variant_of",
           "write_tables", "TRAJECTORY_POINTS"]

#: The sweep of issue 14 (signal weight beta, handover weight gamma; alpha = 1).
BETAS = (0.0, 1.0, 3.0, 10.0, 30.0, 100.0)
GAMMAS = (0.0, 1.0, 3.0, 10.0)
#: The benchmark's evaluation starts (`experiments.sweep.PLANNER_EVAL`).
EVAL_SEED = 12345
EVAL_STARTS = 10
#: Points kept per stored trajectory (figures only; about one per 0.5 m).
TRAJECTORY_POINTS = 400
#: Reward variants of the learners, by their weights (alpha, beta, gamma).
VARIANTS = {(1.0, 0.0, 0.0): "motion", (1.0, 1.0, 0.0): "motion+signal",
            (1.0, 1.0, 1.0): "full"}


@dataclass(frozen=True)
class TradeoffPoint:
    """One oracle solve: a scenario and the weights (1, beta, gamma) of eq. 4.2."""

    scenario: str
    beta: float
    gamma: float

    def __post_init__(self) -> None:
        for name in ("beta", "gamma"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")

    @property
    def weights(self) -> tuple[float, float, float]:
        return (1.0, float(self.beta), float(self.gamma))

    @property
    def key(self) -> str:
        from camp_mujoco.scenario import scenario_label

        return f"{scenario_label(self.scenario)}_b{self.beta:g}_g{self.gamma:g}"


def weight_grid(scenarios: Iterable[str], betas: Sequence[float] = BETAS,
                gammas: Sequence[float] = GAMMAS) -> list[TradeoffPoint]:
    """Every (scenario, beta, gamma), scenario-major. Raises ``ValueError`` for a negative
    or non-finite weight, an empty list or a repeated weight."""
    scenarios, betas, gammas = list(scenarios), list(betas), list(gammas)
    if not scenarios or not betas or not gammas:
        raise ValueError("give at least one scenario, one beta and one gamma")
    for name, values in (("beta", betas), ("gamma", gammas)):
        if len(set(values)) != len(values):
            raise ValueError(f"repeated {name} values: {values}")
    return [TradeoffPoint(s, float(b), float(g)) for s in scenarios for b in betas
            for g in gammas]


def pareto_front(cost: Sequence[float], benefit: Sequence[float]) -> np.ndarray:
    """Indices of the non-dominated points (low ``cost``, high ``benefit``), by cost.

    Point i is dominated when some j has ``cost[j] <= cost[i]`` and ``benefit[j] >=
    benefit[i]`` with one of them strict. Of identical points the first is kept. NaNs are
    never on the front.
    """
    c, b = np.asarray(cost, float).ravel(), np.asarray(benefit, float).ravel()
    if c.shape != b.shape:
        raise ValueError(f"cost and benefit differ in length: {c.shape} vs {b.shape}")
    ok = np.isfinite(c) & np.isfinite(b)
    order = [i for i in np.lexsort((-b, c)) if ok[i]]  # by cost, then best benefit first
    front, best = [], -np.inf
    for i in order:
        if b[i] > best:
            front.append(int(i))
            best = b[i]
    return np.array(front, dtype=int)


def mean_ci(values: Sequence[float], confidence: float = 0.95, n_resamples: int = 2000,
            seed: int = 0) -> tuple[float, float, float]:
    """Mean and its percentile-bootstrap CI over ``values`` (n,); the point itself when
    n < 2 or without spread; NaN values are dropped."""
    from scipy import stats

    x = np.asarray(values, float).ravel()
    x = x[np.isfinite(x)]
    if not x.size:
        return (float("nan"),) * 3
    point = float(x.mean())
    if len(x) < 2 or np.all(x == x[0]):
        return point, point, point
    res = stats.bootstrap((x,), np.mean, confidence_level=confidence, n_resamples=n_resamples,
                          method="percentile", random_state=np.random.default_rng(seed))
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)


# ---------------------------------------------------------------------------- one point
def _evaluate_routes(env, policy, starts) -> tuple[list[dict], list[np.ndarray]]:
    """Per-start metrics (`EpisodeMetrics` fields plus the summed unweighted signal and
    handover terms) and the trajectories, from the fixed ``starts``."""
    from camp_mujoco.experiments.evaluation import run_episode, shortest_length_m
    from camp_mujoco.experiments.metrics import episode_metrics

    layout = env.unwrapped.layout
    rows, tracks = [], []
    for start in starts:
        infos, trajectory = run_episode(env, policy, start)
        m = episode_metrics(infos, shortest_length_m=shortest_length_m(layout, start))
        rows.append({"start": list(start), **m.as_dict(),
                     "signal_term": float(sum(i["reward_signal"] for i in infos)),
                     "handover_term": float(sum(i["reward_handover"] for i in infos))})
        tracks.append(trajectory)
    return rows, tracks


def _summary(rows: list[dict]) -> dict:
    from camp_mujoco.experiments.evaluation import summarize
    from camp_mujoco.experiments.metrics import EpisodeMetrics

    fields = EpisodeMetrics.__dataclass_fields__
    summary = summarize([EpisodeMetrics(**{k: r[k] for k in fields}) for r in rows])
    summary["mean_signal_term"] = float(np.mean([r["signal_term"] for r in rows]))
    summary["mean_handover_term"] = float(np.mean([r["handover_term"] for r in rows]))
    return summary


def _store(out: Path, key: str, record: dict, starts, tracks) -> dict:
    from camp_mujoco.experiments.evaluation import TRAJECTORIES, save_trajectories

    work = out / "work" / key
    work.mkdir(parents=True, exist_ok=True)
    save_trajectories(work / TRAJECTORIES, starts, tracks, max_points=TRAJECTORY_POINTS)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "runs" / f"{key}.json", json.dumps(record, indent=1) + "\n")
    return record


def run_point(point: TradeoffPoint, out, eval_starts: int = EVAL_STARTS,
              eval_seed: int = EVAL_SEED) -> dict:
    """Solve the oracle for ``point``'s weights, evaluate it from the fixed starts, store
    the record (``runs/<key>.json``) and trajectories (``work/<key>/``); returns the record."""
    import gymnasium as gym

    from camp_mujoco.experiments.evaluation import evaluation_starts
    from camp_mujoco.planners.policy import planner_policy

    env = gym.make("camp_mujoco/CampNav-v0", scenario=point.scenario,
                   reward_weights=point.weights)
    try:
        t0 = time.perf_counter()
        policy = planner_policy("oracle", env)  # the benchmark's own oracle
        solve_s = time.perf_counter() - t0
        starts = evaluation_starts(env, eval_starts, eval_seed)
        rows, tracks = _evaluate_routes(env, policy, starts)
        eval_s = time.perf_counter() - t0 - solve_s
    finally:
        env.close()
    chosen = [p[2] for p in policy.plans]
    record = {"key": point.key, "method": "oracle", "scenario": point.scenario,
              "beta": point.beta, "gamma": point.gamma, "weights": list(point.weights),
              "eval_seed": eval_seed, "eval_starts": eval_starts,
              "solve_s": solve_s, "eval_s": eval_s,
              "value_iterations": int(policy.solution.iterations),
              "plans_own": chosen.count("oracle"), "plans_astar": chosen.count("astar"),
              "summary": _summary(rows), "per_start": rows}
    return _store(Path(out), point.key, record, starts, tracks)


def run_astar(scenario: str, out, eval_starts: int = EVAL_STARTS,
              eval_seed: int = EVAL_SEED) -> dict:
    """The network-blind A* reference from the same starts (``runs/<scenario>_astar.json``)."""
    import gymnasium as gym

    from camp_mujoco.experiments.evaluation import evaluation_starts
    from camp_mujoco.planners.astar import AStarPolicy
    from camp_mujoco.scenario import scenario_label

    key = f"{scenario_label(scenario)}_astar"
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario)
    try:
        t0 = time.perf_counter()
        starts = evaluation_starts(env, eval_starts, eval_seed)
        rows, tracks = _evaluate_routes(env, AStarPolicy(env), starts)
        eval_s = time.perf_counter() - t0
    finally:
        env.close()
    record = {"key": key, "method": "astar", "scenario": scenario, "beta": None, "gamma": None,
              "weights": None, "eval_seed": eval_seed, "eval_starts": eval_starts,
              "solve_s": 0.0, "eval_s": eval_s, "summary": _summary(rows), "per_start": rows}
    return _store(Path(out), key, record, starts, tracks)


def _done(out: Path, key: str, eval_starts: int, eval_seed: int) -> bool:
    path = out / "runs" / f"{key}.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    return (record.get("key") == key and record.get("eval_starts") == eval_starts
            and record.get("eval_seed") == eval_seed and "summary" in record)


def _job(args) -> str:
    kind, payload, out, eval_starts, eval_seed = args
    if kind == "astar":
        record = run_astar(payload, out, eval_starts, eval_seed)
    else:
        record = run_point(TradeoffPoint(*payload), out, eval_starts, eval_seed)
    return (f"{record['key']}: solve {record['solve_s']:.1f} s, eval {record['eval_s']:.1f} s, "
            f"time {record['summary']['mean_time_s']:.1f} s, "
            f"RSRP {record['summary']['mean_rsrp_dbm']:.1f} dBm, "
            f"handovers {record['summary']['mean_handovers']:.1f}")


def point_keys(points: Sequence[TradeoffPoint]) -> list[str]:
    """The record keys a sweep of ``points`` stores: ``<scenario>_astar`` once per scenario,
    then each point's key."""
    from camp_mujoco.scenario import scenario_label

    scenarios = dict.fromkeys(p.scenario for p in points)
    return [f"{scenario_label(s)}_astar" for s in scenarios] + [p.key for p in points]


def run_tradeoff(points: Sequence[TradeoffPoint], out, *, eval_starts: int = EVAL_STARTS,
                 eval_seed: int = EVAL_SEED, workers: int = 1, retrace: Collection[str] = (),
                 log=print) -> list[dict]:
    """Run every point not yet stored under ``out`` (plus A* once per scenario) on at most
    ``workers`` processes; returns all stored records of these points and scenarios.

    ``retrace``: keys (of these points, or ``<scenario>_astar``) to run again although
    stored, to rebuild their ``work/`` trajectories; each re-run is compared with the stored
    summary and the comparison logged (the planners are deterministic, so a difference means
    the code changed since the stored run; the new record replaces the old one).
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if isinstance(eval_starts, bool) or not isinstance(eval_starts, int) or eval_starts < 1:
        raise ValueError(f"eval_starts must be an integer >= 1, got {eval_starts!r}")
    from camp_mujoco.scenario import scenario_label

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = point_keys(points)
    unknown = sorted(set(retrace) - set(keys))
    if unknown:
        raise ValueError(f"retrace {unknown}: not among this run's points")
    todo = [k for k in keys if k in retrace or not _done(out, k, eval_starts, eval_seed)]
    before = {r["key"]: r["summary"] for r in load_points(out, [k for k in todo if k in retrace])}
    jobs = [("astar", s, str(out), eval_starts, eval_seed)
            for s in dict.fromkeys(p.scenario for p in points)
            if f"{scenario_label(s)}_astar" in todo]
    jobs += [("oracle", (p.scenario, p.beta, p.gamma), str(out), eval_starts, eval_seed)
             for p in points if p.key in todo]
    log(f"{len(jobs)} runs to do ({len(keys) - len(jobs)} stored"
        + (f", {len(before)} re-run for their trajectories)" if before else ")"))
    if workers == 1:
        for job in jobs:
            log(_job(job))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for line in pool.map(_job, jobs):
                log(line)
    for record in load_points(out, list(before)):
        same = record["summary"] == before[record["key"]]
        log(f"{record['key']}: re-run {'equals' if same else 'DIFFERS FROM'} the stored summary"
            + ("" if same else f" (stored {before[record['key']]}, now {record['summary']})"))
    return load_points(out, keys)


def load_points(out, keys: Sequence[str] | None = None) -> list[dict]:
    """Stored records (all, or those of ``keys`` in that order; missing keys are skipped).
    Raises ``ValueError`` naming a file that is not a readable record."""
    runs = Path(out) / "runs"
    paths = ([runs / f"{k}.json" for k in keys] if keys is not None
             else sorted(p for p in runs.glob("*.json") if not p.name.startswith(".")))
    records = []
    for path in paths:
        if not path.is_file():
            continue
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"{path}: unreadable trade-off record ({exc})") from None
        if not isinstance(record, dict) or record.get("key") != path.stem or "summary" not in record:
            raise ValueError(f"{path}: not a trade-off record")
        records.append(record)
    return records


def order_points(records: list[dict], scenarios: Sequence[str] = ()) -> list[dict]:
    """``records`` by scenario (those of ``scenarios`` first, in that order), A* first,
    then by beta and gamma."""
    rank = {s: i for i, s in enumerate(scenarios)}

    def key(r):
        return (rank.get(r["scenario"], len(rank)), r["scenario"], r["method"] != "astar",
                r.get("beta") or 0.0, r.get("gamma") or 0.0)

    return sorted(records, key=key)


# ---------------------------------------------------------------------------- learners
def variant_of(overrides: Sequence[str]) -> str:
    """The reward variant of a benchmark run from its overrides (``env.reward_weights``):
    "motion", "motion+signal", "full" (the default) or the weights themselves."""
    weights = (1.0, 1.0, 1.0)
    for item in overrides:
        name, _, value = str(item).partition("=")
        if name.strip() == "env.reward_weights":
            weights = tuple(float(w) for w in json.loads(value))
    return VARIANTS.get(weights, json.dumps(list(weights)))


#: Per-seed summary keys aggregated into a learner's point.
LEARNER_KEYS = ("mean_time_s", "mean_rsrp_dbm", "mean_p5_throughput_mbps",
                "mean_throughput_mbps", "mean_time_below_poor_s", "mean_handovers",
                "mean_full_return", "success_rate")


#: Per-start fields averaged over a learner's arrivals (successful starts) -> point keys.
ARRIVAL_FIELDS = {"time_s": "mean_success_time_s", "mean_rsrp_dbm": "arrivals_mean_rsrp_dbm",
                  "mean_throughput_mbps": "arrivals_throughput_mbps",
                  "p5_throughput_mbps": "arrivals_p5_throughput_mbps",
                  "handovers": "arrivals_handovers",
                  "handover_interruption_s": "arrivals_handover_interruption_s"}


def _over_arrivals(record: dict, field: str) -> float:
    """Mean of a per-start field over the run's successful starts (NaN: none, or a run
    stored without that field)."""
    values = [float(row.get(field, float("nan"))) for row in record.get("per_start", ())
              if row.get("success")]
    return float(np.mean(values)) if values else float("nan")


def learner_points(dirs: Iterable, labels: Sequence[str] | None = None) -> list[dict]:
    """One point per (scenario, label, variant) of the learner runs stored in ``camp
    benchmark`` output directories (only those of ``labels`` when given): for each of
    `LEARNER_KEYS` the mean over seeds of the per-seed summary and its 95 % bootstrap CI
    (``<key>_ci``; NaN for a metric the runs did not record, e.g. runs stored before the
    link metrics existed), the seed count, the directory (``source``), the run records by
    seed (``records``); and
    the `ARRIVAL_FIELDS` (``mean_success_time_s``, ``arrivals_*``): the mean over seeds of
    each seed's mean over its successful starts, what the Pareto figure plots (a failed
    start runs to the 1000-decision limit, 3000 s, and would mix wandering into the link
    metrics); seeds without a success are dropped from those."""
    groups: dict[tuple, list[dict]] = {}
    sources: dict[tuple, str] = {}
    for d in dirs:
        for path in sorted(Path(d, "runs").glob("*.json")):
            if path.name.startswith("."):
                continue
            record = json.loads(path.read_text())
            if record.get("method") in ("astar", "oracle") or "summary" not in record:
                continue
            label = record.get("label") or record["method"]
            if labels is not None and label not in labels:
                continue
            key = (record["scenario"], label, variant_of(record.get("overrides", ())))
            groups.setdefault(key, []).append(record)
            sources[key] = str(d)
    points = []
    for (scenario, label, variant), runs in sorted(groups.items()):
        point = {"scenario": scenario, "label": label, "variant": variant, "seeds": len(runs),
                 "source": sources[(scenario, label, variant)],
                 "records": {r["seed"]: r for r in runs}}
        for k in LEARNER_KEYS:
            values = [r["summary"].get(k, float("nan")) for r in runs]
            point[k], low, high = mean_ci(values)
            point[f"{k}_ci"] = [low, high]
        for field, name in ARRIVAL_FIELDS.items():
            per_seed = [_over_arrivals(r, field) for r in runs]
            point[name], low, high = mean_ci(per_seed)
            point[f"{name}_ci"] = [low, high]
        point["seeds_with_success"] = int(np.isfinite(
            [_over_arrivals(r, "time_s") for r in runs]).sum())
        points.append(point)
    return points


def learner_tracks(points: list[dict], scenario: str, seed: int = 0,
                   n_starts: int = 5) -> list[dict]:
    """The greedy evaluation routes of training seed ``seed`` of each learner point of
    ``scenario`` (`learner_points`, whose ``records`` it reads), for the trajectory
    figure: one dict per point whose run left its trajectories in ``<source>/work/<key>/``
    (``label``, ``variant``, that run's ``summary``, ``tracks``: the first ``n_starts``
    (T_i, 2) paths [m]). Points whose run has no stored trajectories (``work/`` is not
    committed) are left out."""
    from camp_mujoco.experiments.evaluation import TRAJECTORIES, load_trajectories

    found = []
    for point in points:
        record = point["records"].get(seed) if point["scenario"] == scenario else None
        if record is None:
            continue
        file = Path(point["source"], "work", record["key"], TRAJECTORIES)
        if file.is_file():
            found.append({"label": point["label"], "variant": point["variant"],
                          "summary": record["summary"],
                          "tracks": load_trajectories(file)[1][:n_starts]})
    return found


# ---------------------------------------------------------------------------- checks
def monotonicity(records: list[dict], tolerance: float = 1e-6) -> list[dict]:
    """The oracle MDP's exact properties checked on the *evaluated* routes, per scenario:
    along beta (at each gamma) the mean summed signal term must not fall, along gamma (at
    each beta) the mean handover count must not rise. Returns one row per scenario:
    ``{"scenario", "signal_pairs", "signal_violations", "handover_pairs",
    "handover_violations"}``, each violation ``(fixed weight, from, to, value from, value
    to)``. On the env the oracle is its MDP's policy with a lookahead and the fortification
    (A*'s plan where it scores more under the point's weights), so the MDP's guarantee does
    not carry over exactly; this measures by how much it does not."""
    by: dict[str, dict] = {}
    for r in records:
        if r["method"] == "oracle":
            by.setdefault(r["scenario"], {})[(r["beta"], r["gamma"])] = r["summary"]
    rows = []
    for scenario, d in by.items():
        betas, gammas = sorted({b for b, _ in d}), sorted({g for _, g in d})
        row = {"scenario": scenario, "signal_pairs": 0, "signal_violations": [],
               "handover_pairs": 0, "handover_violations": []}
        for g in gammas:
            line = [(b, d[(b, g)]["mean_signal_term"]) for b in betas if (b, g) in d]
            for (b1, v1), (b2, v2) in zip(line, line[1:]):
                row["signal_pairs"] += 1
                if v2 < v1 - tolerance:
                    row["signal_violations"].append((g, b1, b2, v1, v2))
        for b in betas:
            line = [(g, d[(b, g)]["mean_handovers"]) for g in gammas if (b, g) in d]
            for (g1, v1), (g2, v2) in zip(line, line[1:]):
                row["handover_pairs"] += 1
                if v2 > v1 + tolerance:
                    row["handover_violations"].append((b, g1, g2, v1, v2))
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------- tables
_COLUMNS = ("scenario", "method", "beta", "gamma", "success_rate", "mean_time_s",
            "mean_relative_path_length", "mean_full_return", "mean_rsrp_dbm",
            "mean_throughput_mbps", "mean_p5_throughput_mbps", "mean_time_below_poor_s",
            "mean_outage_s", "mean_handovers", "mean_handover_interruption_s",
            "mean_signal_term", "mean_handover_term", "on_front_rsrp", "on_front_p5",
            "plans_own", "plans_astar", "solve_s", "eval_s")


def _rows(records: list[dict]) -> list[dict]:
    """One flat row per record, with its Pareto membership (time against mean RSRP and
    against the 5th-percentile throughput, among the planner rows of its scenario, the
    oracle points and A*, whose every start reached the goal: a route that collides early
    is short, not fast)."""
    rows = []
    for r in records:
        rows.append({"scenario": r["scenario"], "method": r["method"], "beta": r.get("beta"),
                     "gamma": r.get("gamma"), **r["summary"],
                     "plans_own": r.get("plans_own", ""), "plans_astar": r.get("plans_astar", ""),
                     "solve_s": r["solve_s"], "eval_s": r["eval_s"],
                     "on_front_rsrp": "", "on_front_p5": ""})
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        idx = [i for i, r in enumerate(rows) if r["scenario"] == scenario
               and r["method"] in ("oracle", "astar") and r["success_rate"] == 1.0]
        if not idx:
            continue
        t = [rows[i]["mean_time_s"] for i in idx]
        for column, metric in (("on_front_rsrp", "mean_rsrp_dbm"),
                               ("on_front_p5", "mean_p5_throughput_mbps")):
            front = set(pareto_front(t, [rows[i][metric] for i in idx]).tolist())
            for j, i in enumerate(idx):
                rows[i][column] = j in front
    return rows


def _fmt(value, digits: int = 1) -> str:
    if value is None or value == "":
        return "-"
    if isinstance(value, bool):
        return "yes" if value else ""
    if isinstance(value, float) and math.isnan(value):
        return "-"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def write_tables(records: list[dict], out, command: str, machine: str,
                 learners: Sequence[dict] = ()) -> None:
    """``results.csv`` (every column of `_COLUMNS`) and ``results.md`` (per scenario: A* and
    the oracle points; learners' points when given) in ``out``, atomically."""
    out = Path(out)
    rows = _rows(records)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=_COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow(r)
    atomic_write_text(out / "results.csv", buf.getvalue())
    lines = [
        "# Communication trade-off: the oracle over reward weights (1, beta, gamma)", "",
        f"Command: `{command}`", "", f"Machine: {machine}", "",
        "Each row: one route policy evaluated from the same 10 fixed starts (eval_seed "
        f"{records[0]['eval_seed'] if records else EVAL_SEED}) on the kinematic env; means "
        "over the starts. Time: simulated travel time to the goal [s]; rel. path: length / A* "
        "shortest; return: the full reward (1, 1, 1); RSRP: time-weighted mean serving RSRP; "
        "thr / p5 thr: time-weighted mean / 5th-percentile downlink throughput [Mbit/s]; "
        "< -100: time below -100 dBm [s]; outage: time at zero throughput (SINR < -10 dB) "
        "[s]; HO: handovers; HO int.: their interruption at 40 ms each [ms]; front: on the "
        "Pareto front of time against mean RSRP / against p5 throughput among the planner "
        "rows (oracle points and A*) that reach the goal from every start; own / A*: starts where the oracle followed its own plan / A*'s (its "
        "fortification, decided under the row's weights).", ""]
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        lines += [f"## {scenario}", "",
                  "| method | beta | gamma | success | time [s] | rel. path | return | RSRP [dBm] "
                  "| thr | p5 thr | < -100 [s] | outage [s] | HO | HO int. [ms] | front RSRP "
                  "| front p5 | own / A* | solve [s] |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in (r for r in rows if r["scenario"] == scenario):
            lines.append(
                f"| {r['method']} | {_fmt(r['beta'], 0)} | {_fmt(r['gamma'], 0)} | "
                f"{r['success_rate']:.2f} | {r['mean_time_s']:.1f} | "
                f"{_fmt(r['mean_relative_path_length'], 2)} | {r['mean_full_return']:.1f} | "
                f"{r['mean_rsrp_dbm']:.1f} | {_fmt(r['mean_throughput_mbps'], 0)} | "
                f"{_fmt(r['mean_p5_throughput_mbps'], 0)} | {r['mean_time_below_poor_s']:.1f} | "
                f"{_fmt(r['mean_outage_s'], 2)} | {r['mean_handovers']:.1f} | "
                f"{1000 * r['mean_handover_interruption_s']:.0f} | "
                f"{_fmt(r['on_front_rsrp'])} | {_fmt(r['on_front_p5'])} | "
                f"{_fmt(r['plans_own'])} / {_fmt(r['plans_astar'])} | {r['solve_s']:.1f} |")
        mine = [p for p in learners if p["scenario"] == scenario]
        if mine:
            lines += ["", f"Learners on {scenario} (greedy policies from the same starts, mean "
                      "over seeds with 95 % bootstrap CI; every variant scored with the full "
                      "reward; success, return and < -100 over all starts; time, RSRP, thr, "
                      "p5 thr, HO and HO int. over the arrivals: each seed's mean over its "
                      "successful starts, as in the figure; `-` where the runs did not "
                      "record the metric):", "",
                      "| learner | variant | seeds | success | time of arrivals [s] | return "
                      "| RSRP [dBm] | thr | p5 thr | < -100 [s] | HO | HO int. [ms] | runs |",
                      "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
            for p in mine:
                def ci(k, d=1, scale=1.0):
                    lo, hi = p[f"{k}_ci"]
                    if not math.isfinite(p[k]):
                        return "-"
                    return f"{scale * p[k]:.{d}f} [{scale * lo:.{d}f}, {scale * hi:.{d}f}]"
                lines.append(f"| {p['label']} | {p['variant']} | {p['seeds']} | "
                             f"{ci('success_rate', 2)} | {ci('mean_success_time_s')} | "
                             f"{ci('mean_full_return')} | {ci('arrivals_mean_rsrp_dbm')} | "
                             f"{ci('arrivals_throughput_mbps', 0)} | "
                             f"{ci('arrivals_p5_throughput_mbps', 0)} | "
                             f"{ci('mean_time_below_poor_s')} | {ci('arrivals_handovers')} | "
                             f"{ci('arrivals_handover_interruption_s', 0, 1000.0)} | "
                             f"{Path(p['source']).name} |")
        lines.append("")
    checks = monotonicity(records)
    if checks:
        lines += ["## Monotonicity on the evaluated routes", "",
                  "Exact on the oracle's MDP (tests/planners/test_oracle_tradeoff.py); on the "
                  "env the policy adds a lookahead and the fortification, so it is measured "
                  "here: adjacent weight pairs where the mean summed signal term fell as beta "
                  "rose (at fixed gamma), or the mean handover count rose as gamma rose (at "
                  "fixed beta).", "",
                  "| scenario | signal pairs | signal violations (gamma: beta from -> to, "
                  "term from -> to) | handover pairs | handover violations |",
                  "|---|---|---|---|---|"]
        for c in checks:
            sig = "; ".join(f"{g:g}: {b1:g} -> {b2:g}, {v1:.4f} -> {v2:.4f}"
                            for g, b1, b2, v1, v2 in c["signal_violations"]) or "none"
            ho = "; ".join(f"beta {b:g}: gamma {g1:g} -> {g2:g}, {v1:.1f} -> {v2:.1f}"
                           for b, g1, g2, v1, v2 in c["handover_violations"]) or "none"
            lines.append(f"| {c['scenario']} | {c['signal_pairs']} | {sig} | "
                         f"{c['handover_pairs']} | {ho} |")
        lines.append("")
    atomic_write_text(out / "results.md", "\n".join(lines))
