"""``camp benchmark``: Q-ODA against grid Q-learning, SVQ, SOM and the map-aware planners.

    camp benchmark [--scenarios a,b] [--methods grid_K49,...,oracle] [--seeds 10]
        [--episodes 400] [--eval-starts 10] [--reward-variants] [--set KEY=VALUE]
        [--batched N] [--executor process|ray|serial] [--workers N] [--no-figures] [--out DIR]

(``python benchmarks/grid_vs_oda.py`` is the same command with ``--out`` defaulting to
``benchmarks/results/grid_vs_oda``.)

Every run is a `RunSpec` executed by `camp_mujoco.experiments.sweep` (one result file per
run, keyed by the spec, so an interrupted sweep resumes where it stopped and a finished one
is only re-aggregated). Learners are trained on the kinematic env with the shipped configs
(grid-like quantizers span each hall; grids at three budgets, K = 49, 121, 400) and
evaluated greedily on the same seeded starts as the planners; every method is scored with
the thesis's full reward (all terms weighted 1). Learners train per sample (`training.train`)
unless ``--batched N`` trains them on N parallel episodes (`batched_training.train_batched`;
a different learner, so its runs are stored under other keys and the tables say which path
produced them; the masked learners have no batched path). ``--reward-variants`` adds Q-ODA trained
with the motion-only and motion + signal rewards (thesis Fig. 5.13 / 5.15), still scored
with the full reward.

Outputs in ``--out``: ``runs/`` (one JSON per run), ``work/`` (training artefacts and
evaluation trajectories), ``results.csv`` (every run), ``results.md`` (IQM over seeds of the
per-seed mean full return with 95 % bootstrap CIs, success rates, fraction of the oracle's
return) and figures (`camp_mujoco.experiments.figures`):
``curves_<scenario>.png`` (learning curves with CI bands), ``trajectories_<scenario>.png``
(each method from the same starts over the RSRP map), ``oda_voronoi_<scenario>.png`` (ODA
codevectors, Voronoi cells and greedy actions), ``oda_K_<scenario>.png`` (codevectors over
training).

The command's argparse definition is `camp_mujoco.cli.benchmark`; the method tables are the
constants below (`METHODS`, `GRID_BINS`, `JITTER_GRIDS`, `MATCHED_BUDGETS`,
`REWARD_VARIANTS`, ...).

Bad input (an unknown method or scenario, an unknown config key in ``--set``, a bad
number) is an error naming it before anything is run or written.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections import defaultdict
from pathlib import Path

import numpy as np

from camp_mujoco.experiments.deep_rl import track_of
from camp_mujoco.experiments.figures import (codebook_figure, draw_map, draw_tracks, pyplot,
                                             save_figure)
from camp_mujoco.experiments.evaluation import LINK_SUMMARY_FIELDS
from camp_mujoco.experiments.metrics import (HANDOVER_INTERRUPTION_S, fraction_of_oracle, iqm_ci,
                                             iqm_difference_ci)
from camp_mujoco.experiments.provenance import machine_line
from camp_mujoco.experiments.sweep import (DEEP_RL_METHODS, PLANNERS, RunSpec, SweepError,
                                          load_results, run_sweep)
from camp_mujoco.files.atomic import atomic_write_text
from camp_mujoco.scenario import scenario_label

__all__ = ["METHODS", "GRID_BINS", "JITTER_GRIDS", "REWARD_VARIANTS", "DEFAULT_OUT", "bounds_overrides",
           "build_specs", "aggregate", "attach_training_info", "write_tables", "write_figures",
           "run_benchmark"]

#: Learners on the masked track: ``masked_<method>`` is ``<method>`` acting, bootstrapping
#: and exploring over the headings the env's lidar mask allows (``agent.use_action_mask``;
#: the dynamics and the reward are unchanged, a masked heading would still collide).
MASKED_LEARNERS = ("grid_K121", "oda", "voda")
MASKED_PREFIX = "masked_"
#: Learners with exploring starts: ``explore_<method>`` is ``<method>`` whose training
#: episodes in the first half of the budget start, with probability 0.5, from a rarely
#: visited position the robot has reached (`camp_mujoco.experiments.explore_starts`); the
#: second half starts in the start region only. Evaluation starts are unchanged.
EXPLORE_LEARNERS = ("grid_K49", "grid_K121", "voda_K49", "voda_K121")
EXPLORE_PREFIX = "explore_"
#: Learners with replayed Q updates and an averaged greedy policy: ``replay_<method>`` is
#: ``<method>`` that replays 4 stored transitions after each one (``agent.replay_batch``)
#: and whose greedy policy reads Q averaged over the last 100 episode ends
#: (``agent.q_average``, `camp_mujoco.agents.hybrid_q`). Evaluation starts are unchanged.
REPLAY_LEARNERS = ("grid_K49", "grid_K121", "voda_K49", "voda_K121")
REPLAY_PREFIX = "replay_"
#: Learners of the replay track whose final policy is selected on validation starts:
#: ``select_<method>`` is ``replay_<method>`` that evaluates its greedy policy every 50
#: episodes from 10 validation starts (another seed than the evaluation starts') and ends
#: with the best agent (`camp_mujoco.experiments.selection`). Evaluation starts are unchanged.
SELECT_LEARNERS = REPLAY_LEARNERS
SELECT_PREFIX = "select_"
#: Grid learners: label -> bins per axis (an n x n grid over the hall).
GRID_BINS = {"grid_K49": 7, "grid_K81": 9, "grid_K100": 10, "grid_K121": 11, "grid_K400": 20}
#: ODA-family runs at a grid's budget: label -> (config, K_max) (matched-budget comparisons,
#: one per budget of `GRID_BINS` up to the issue's 150 codevectors)
MATCHED_BUDGETS = {f"{q}_K{b * b}": (q, b * b) for q in ("oda", "voda")
                   for b in GRID_BINS.values() if b * b <= 150}
METHODS = ("grid_K49", "grid_K81", "grid_K100", "grid_K121", "grid_K400", "jitter_grid_K121", "jitter_linf_grid_K121", "svq", "som", "oda", "voda",
           "voda_loop", "voda_cell", "voda_conflict", "voda_relax", "voda_geo", "kdtree",
           "astar", "oracle", *MATCHED_BUDGETS,
           *(MASKED_PREFIX + m for m in MASKED_LEARNERS),
           *(EXPLORE_PREFIX + m for m in EXPLORE_LEARNERS),
           *(REPLAY_PREFIX + m for m in REPLAY_LEARNERS),
           *(SELECT_PREFIX + m for m in SELECT_LEARNERS))
#: Overrides that put a learner on the masked track.
MASK_OVERRIDES = ("env.kwargs.action_mask=true", "agent.use_action_mask=true")
#: Overrides of the exploring-start learners (and ``training.explore_until`` = half the
#: episodes, set in `build_specs`).
EXPLORE_OVERRIDES = ("training.explore_starts=0.5",)
#: Overrides of the replaying learners (the grid's config has no replay buffer of its own).
REPLAY_OVERRIDES = ("agent.replay_capacity=50000", "agent.replay_batch=4", "agent.q_average=100")
#: Overrides of the selecting learners: the replay track's plus validation.
SELECT_OVERRIDES = (*REPLAY_OVERRIDES, "training.select_starts=10", "training.select_every=50")
#: The tracks other than the blind one: (method prefix, learners on it).
PREFIXED_TRACKS = ((MASKED_PREFIX, MASKED_LEARNERS), (EXPLORE_PREFIX, EXPLORE_LEARNERS),
                   (REPLAY_PREFIX, REPLAY_LEARNERS), (SELECT_PREFIX, SELECT_LEARNERS))
#: Each prefixed track's overrides (the exploring track adds ``explore_until`` in
#: `build_specs`) and why ``--batched`` refuses it.
TRACK_OVERRIDES = {MASKED_PREFIX: MASK_OVERRIDES, EXPLORE_PREFIX: EXPLORE_OVERRIDES,
                   REPLAY_PREFIX: REPLAY_OVERRIDES, SELECT_PREFIX: SELECT_OVERRIDES}
UNBATCHED_TRACKS = {
    MASKED_PREFIX: "need the env's lidar action mask, which the native vector env does not have",
    EXPLORE_PREFIX: "use exploring starts, which have no batched path",
    REPLAY_PREFIX: "use replayed Q updates and averaged values, which have no batched path",
    SELECT_PREFIX: "use replayed Q updates and policy selection, which have no batched path",
}
#: Decisions each deep-RL baseline (``--methods dqn,ppo,maskable_ppo``) trains for.
DEFAULT_DEEP_RL_STEPS = 300_000
#: Controls for the cells' shape: label -> (the grid of `GRID_BINS` it perturbs, jitter
#: [cell widths], metric). That grid's K and density, its centres moved by up to jitter / 2
#: cells and states assigned to the nearest (`GridQuantizer`) in the metric: "euclidean"
#: (Voronoi cells), or "chebyshev" (the max norm: cell sides along the axes and diagonals,
#: the eight headings; a control for the boundaries' orientation, session 16). Each training
#: seed draws its own centres (``jitter_seed`` = the seed). Not a "grid" in the comparison
#: tables: no learner is measured against it.
JITTER_GRIDS = {"jitter_grid_K121": ("grid_K121", 0.5, "euclidean"),
                "jitter_linf_grid_K121": ("grid_K121", 0.5, "chebyshev")}
#: Online VQ learners compared with the grids (their own rows in the comparison table).
#: Learners whose codebook is drawn (codevector-count curves, Voronoi figures).
CODEBOOK_LEARNERS = ("oda", "voda", "voda_loop", "voda_conflict", "voda_relax", "voda_geo", "kdtree")
VQ_LEARNERS = (*CODEBOOK_LEARNERS, *MATCHED_BUDGETS)
REWARD_VARIANTS = {"oda_motion": [1.0, 0.0, 0.0], "oda_motion_signal": [1.0, 1.0, 0.0]}
DEFAULT_OUT = "camp_results/benchmark"


# ---------------------------------------------------------------------------- specs
def _is_grid(learner: str) -> bool:
    """A learner trained with the grid config (the grids and their jittered controls)."""
    return learner.startswith("grid") or learner in JITTER_GRIDS


def bounds_overrides(method: str, scenario: str) -> list[str]:
    """Grid-like quantizers (grid, SVQ, SOM) span the hall of the scenario."""
    from camp_mujoco.scenario import load_scenario

    layout = load_scenario(scenario).layout
    if _is_grid(method) or method in ("svq", "som"):
        return ["quantizer.params.low=[0.0, 0.0]",
                f"quantizer.params.high=[{layout.width}, {layout.depth}]"]
    return []


def _int_at_least(name: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise SweepError(f"{name} {value!r}: must be an integer >= {minimum}")
    return value


def build_specs(scenarios, methods, seeds: int, episodes: int, eval_starts: int,
                reward_variants: bool, overrides=(),
                deep_rl_steps: int = DEFAULT_DEEP_RL_STEPS, n_envs: int = 1,
                first_seed: int = 0) -> list[RunSpec]:
    """The runs of a benchmark: every scenario x method (x seed for learners).

    Learners train on seeds ``first_seed .. first_seed + seeds - 1`` (a confirmation on
    seeds nobody has seen sets ``first_seed``); the planners are deterministic and run once.

    ``overrides`` (``KEY=VALUE``) are applied to every learner run after the benchmark's own
    (not to the deep-RL baselines, which train ``deep_rl_steps`` decisions). ``n_envs``:
    the Q-learners' training path (`RunSpec.n_envs`; 1 per sample, N > 1 batched).
    Raises `SweepError` for an unknown method, a bad count or a masked learner with
    ``n_envs > 1``.
    """
    scenarios, methods = list(scenarios), list(methods)
    unknown = [m for m in methods if m not in METHODS + DEEP_RL_METHODS]
    if unknown:
        raise SweepError(f"unknown methods {unknown}; known: "
                         f"{', '.join(METHODS + DEEP_RL_METHODS)}")
    deep_rl_steps = _int_at_least("--deep-rl-steps", deep_rl_steps)
    n_envs = _int_at_least("--batched", n_envs)
    for prefix, why in UNBATCHED_TRACKS.items():
        refused = [m for m in methods if m.startswith(prefix)]
        if n_envs > 1 and refused:
            raise SweepError(f"--batched {n_envs}: {', '.join(refused)} {why}; run them "
                             "without --batched")
    if not scenarios or not methods:
        raise SweepError("give at least one scenario and one method")
    seeds, episodes, eval_starts = (_int_at_least("--seeds", seeds),
                                    _int_at_least("--episodes", episodes),
                                    _int_at_least("--eval-starts", eval_starts))
    first_seed = _int_at_least("--first-seed", first_seed, minimum=0)
    seed_range = range(first_seed, first_seed + seeds)
    training = [f"training.episodes={episodes}", f"training.eval_every={max(1, episodes // 8)}",
                f"training.checkpoint_every={max(1, episodes // 4)}",
                f"training.eval_starts={eval_starts}"]
    specs = []
    for scenario in scenarios:
        for method in methods:
            if method in PLANNERS:  # the same evaluation starts as the learners
                specs.append(RunSpec(method, scenario, 0,
                                     (f"training.eval_starts={eval_starts}",), method))
                continue
            if method in DEEP_RL_METHODS:  # same starts, a budget in decisions
                specs += [RunSpec(method, scenario, seed,
                                  (f"deep_rl.total_steps={deep_rl_steps}",
                                   f"training.eval_starts={eval_starts}"), method)
                          for seed in seed_range]
                continue
            prefix = next((p for p, _ in PREFIXED_TRACKS if method.startswith(p)), "")
            learner = method.removeprefix(prefix)
            config = "grid" if _is_grid(learner) else learner
            extra = bounds_overrides(learner, scenario)
            grid, jitter, metric = JITTER_GRIDS.get(learner, (learner, 0.0, "euclidean"))
            if grid in GRID_BINS:
                b = GRID_BINS[grid]
                extra.append(f"quantizer.params.bins=[{b}, {b}]")
            if jitter:
                extra.append(f"quantizer.params.jitter={jitter}")
            if metric != "euclidean":  # the default: the Euclidean control's keys stay as stored
                extra.append(f'quantizer.params.jitter_metric="{metric}"')
            if learner in MATCHED_BUDGETS:
                config, k_max = MATCHED_BUDGETS[learner]
                extra.append(f"quantizer.params.K_max={k_max}")
            extra += TRACK_OVERRIDES.get(prefix, ())
            if prefix == EXPLORE_PREFIX:
                extra.append(f"training.explore_until={max(1, episodes // 2)}")
            for seed in seed_range:
                own = ([f"quantizer.params.jitter_seed={seed}"] if learner in JITTER_GRIDS
                       else [])
                specs.append(RunSpec(config, scenario, seed,
                                     tuple(training + extra + own + list(overrides)), method,
                                     n_envs))
        if reward_variants and "oda" in methods:
            for label, weights in REWARD_VARIANTS.items():
                for seed in seed_range:
                    specs.append(RunSpec("oda", scenario, seed,
                                         tuple(training + [f"env.reward_weights={weights}"]
                                               + list(overrides)), label, n_envs))
    return specs


# ---------------------------------------------------------------------------- tables
def attach_training_info(records: list[dict], out: Path) -> None:
    """Final K and the learning curve of each learner run, from its work directory."""
    for r in records:
        curve = Path(out) / "work" / r["key"] / "curve.csv"
        if curve.is_file():
            with open(curve) as f:
                rows = list(csv.DictReader(f))
            r["curve"] = rows
            if r.get("K") is not None:
                r["final_K"] = float(r["K"])
            elif rows:
                r["final_K"] = float(rows[-1]["K"])
        elif r.get("K") is not None:
            r["final_K"] = float(r["K"])


def _final_k(runs: list[dict]) -> float:
    ks = [r.get("final_K", r.get("K")) for r in runs]
    ks = [k for k in ks if k is not None]
    return float(np.mean(ks)) if ks else float("nan")


def _mean_link(runs: list[dict], field: str) -> float:
    """Mean over seeds of a link metric of the runs' summaries (NaN when a run was stored
    before the link metrics existed)."""
    values = [r["summary"].get(field) for r in runs]
    return float(np.mean(values)) if values and all(v is not None for v in values) else float("nan")


def aggregate(records: list[dict]) -> list[dict]:
    """One row per (scenario, label): IQM over seeds of each seed's mean full return, with
    a 95 % bootstrap CI, mean success rate and mean final K; ``fraction_of_oracle`` is
    `camp_mujoco.experiments.metrics.fraction_of_oracle` of the row's IQM and the oracle
    row's (NaN without an oracle row or when the oracle's IQM is not positive)."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in records:
        groups[(scenario_label(r["scenario"]), r["label"] or r["method"])].append(r)
    rows = []
    for (scenario, label), runs in sorted(groups.items()):
        returns = np.array([r["summary"]["mean_full_return"] for r in runs])
        point, low, high = iqm_ci(returns)
        rows.append({
            "scenario": scenario, "method": label, "seeds": len(runs),
            "iqm_full_return": point, "ci_low": low, "ci_high": high,
            "success_rate": float(np.mean([r["summary"]["success_rate"] for r in runs])),
            "mean_handovers": float(np.mean([r["summary"]["mean_handovers"] for r in runs])),
            "mean_rsrp_dbm": float(np.mean([r["summary"]["mean_rsrp_dbm"] for r in runs])),
            "K": _final_k(runs),
            **{field: _mean_link(runs, field)
               for field in (*LINK_SUMMARY_FIELDS, "mean_time_below_poor_s")},
        })
    oracle = {r["scenario"]: r["iqm_full_return"] for r in rows if r["method"] == "oracle"}
    for row in rows:
        ref = oracle.get(row["scenario"])
        row["fraction_of_oracle"] = (fraction_of_oracle(row["iqm_full_return"], ref)
                                     if ref is not None else float("nan"))
    return rows


def oda_vs_equal_k_grid(records: list[dict], rows: list[dict]) -> list[dict]:
    """Per scenario and online VQ learner (`VQ_LEARNERS`: oda, voda and their matched-budget
    runs; their ``masked_``, ``explore_``, ``replay_`` and ``select_`` runs against the grids
    of the same track) with grid rows: the learner against the grid budget of its track whose K is
    nearest to its mean final K (``"nearest K"``) and, for a matched-budget run
    ``X_K<n>``, against ``grid_K<n>`` (``"same K_max"``); a prefixed matched-budget run
    also against the blind track's ``grid_K<n>`` when that ran (``"same K_max, blind
    grid"``). Returns rows with the IQM difference of the per-seed mean full returns (learner - grid) and its 95 % bootstrap CI (seeds resampled independently), and
    both success rates."""
    by_label: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in records:
        by_label[(scenario_label(r["scenario"]), r["label"] or r["method"])].append(
            r["summary"]["mean_full_return"])
    table = {(r["scenario"], r["method"]): r for r in rows}
    out = []
    for scenario in sorted({r["scenario"] for r in rows}):
        for learner in (*VQ_LEARNERS, *(prefix + m for prefix, members in PREFIXED_TRACKS
                                         for m in members if m in VQ_LEARNERS)):
            prefix = next((p for p, _ in PREFIXED_TRACKS if learner.startswith(p)), "")
            grids = [r for (sc, m), r in table.items() if sc == scenario
                     and m.startswith(prefix + "grid") and not math.isnan(r["K"])]
            oda = table.get((scenario, learner))
            if oda is None or math.isnan(oda["K"]):
                continue
            pairs = ([("nearest K", min(grids, key=lambda r: (abs(r["K"] - oda["K"]), r["K"])))]
                     if grids else [])
            base = learner.removeprefix(prefix)
            if base in MATCHED_BUDGETS:
                k_max = MATCHED_BUDGETS[base][1]
                same = table.get((scenario, f"{prefix}grid_K{k_max}"))
                pairs = [("same K_max", same)] if same is not None else []
                blind = table.get((scenario, f"grid_K{k_max}")) if prefix else None
                if blind is not None:  # the plain grid as well: what the track adds to both
                    pairs.append(("same K_max, blind grid", blind))
            for basis, grid in pairs:
                diff, low, high = iqm_difference_ci(by_label[(scenario, learner)],
                                                    by_label[(scenario, grid["method"])])
                out.append({"scenario": scenario, "learner": learner, "basis": basis,
                            "grid": grid["method"], "grid_K": grid["K"],
                            "oda_K": oda["K"], "difference": diff, "ci_low": low, "ci_high": high,
                            "oda_success": oda["success_rate"], "grid_success": grid["success_rate"],
                            "oda_seeds": oda["seeds"], "grid_seeds": grid["seeds"]})
    return out


CSV_FIELDS = ("key", "scenario", "label", "method", "seed", "success_rate", "mean_full_return",
              "iqm_full_return", "collision_rate", "mean_decisions", "mean_relative_path_length",
              "mean_rsrp_dbm", "mean_time_below_poor_s", "mean_handovers", *LINK_SUMMARY_FIELDS,
              "final_K", "wall_s")


def write_tables(records: list[dict], rows: list[dict], out: Path, command: str) -> None:
    """``results.csv`` (one row per run) and ``results.md`` (the aggregated table)."""
    out = Path(out)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for r in records:
        writer.writerow({**r, **r["summary"], "final_K": r.get("final_K", "")})
    atomic_write_text(out / "results.csv", buf.getvalue())

    paths = sorted({r.get("n_envs", 1) for r in records
                    if r["method"] not in PLANNERS + DEEP_RL_METHODS})
    training_path = ("Learners trained " + " and ".join(
        "per sample (`camp train`)" if n == 1 else f"batched on N = {n} parallel episodes "
        "(`camp train --batched`)" for n in paths) + "." if paths else "")
    lines = [
        "# Q-ODA vs grid Q-learning vs map-aware planners (full reward)", "",
        f"Command: `{command}`", "",
        f"Machine: {machine_line()}.", "",
        "IQM over seeds of each seed's mean full return on the fixed evaluation starts, "
        "with 95 % percentile-bootstrap CIs; success rate averaged over seeds; K = final "
        "number of codevectors (table rows for grids). Planners are deterministic (one row).",
        "", *([training_path, ""] if training_path else []),
        "Track: `blind` (the thesis task, no action mask) or `masked` (the learner acts on "
        "the headings the lidar mask allows; same dynamics and reward). `explore_*` "
        "learners are blind; in the first half of the budget half their training episodes "
        "start from a rarely visited position the robot has reached "
        "(`training.explore_starts = 0.5`, `explore_until` = episodes / 2), and they are "
        "evaluated from the same starts as every other method. `replay_*` learners are "
        "blind; they replay 4 stored transitions after each one (`agent.replay_batch = 4`) "
        "and their greedy policy reads Q averaged over the last 100 episode ends "
        "(`agent.q_average = 100`). `select_*` learners are `replay_*` learners that end "
        "with the agent whose greedy policy did best on 10 validation starts of another "
        "seed than the evaluation starts, checked every 50 episodes "
        "(`training.select_starts = 10`).", "",
        "| scenario | method | track | seeds | K | IQM full return [95 % CI] | "
        "fraction of oracle | success | handovers | mean RSRP [dBm] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        k = "-" if math.isnan(row["K"]) else f"{row['K']:.0f}"
        frac = "-" if math.isnan(row["fraction_of_oracle"]) else f"{row['fraction_of_oracle']:.2f}"
        lines.append(
            f"| {row['scenario']} | {row['method']} | {track_of(row['method'])} | "
            f"{row['seeds']} | {k} | "
            f"{row['iqm_full_return']:.1f} [{row['ci_low']:.1f}, {row['ci_high']:.1f}] | "
            f"{frac} | {row['success_rate']:.2f} | {row['mean_handovers']:.2f} | "
            f"{row['mean_rsrp_dbm']:.1f} |")
    linked = [row for row in rows if not math.isnan(row["mean_throughput_mbps"])]
    if linked:
        lines += [
            "", "## Link quality along the evaluated paths", "",
            "Means over seeds of each seed's mean over the evaluation starts "
            "(`camp_mujoco.experiments.metrics`): downlink throughput along the path "
            "(time-weighted mean and 5th percentile of the radio samples), time in outage "
            "(SINR below -10 dB), time with serving RSRP below -100 dBm, and the "
            f"interruption the handovers cause ({HANDOVER_INTERRUPTION_S * 1000:.0f} ms each). "
            "A method whose runs were stored before the link metrics existed has no row "
            "(re-running them adds it).", "",
            "| scenario | method | mean throughput [Mbit/s] | 5th-percentile throughput [Mbit/s] | "
            "outage [s] | time below -100 dBm [s] | handover interruption [s] |",
            "|---|---|---|---|---|---|---|",
        ]
        lines += [f"| {row['scenario']} | {row['method']} | {row['mean_throughput_mbps']:.0f} | "
                  f"{row['mean_p5_throughput_mbps']:.0f} | {row['mean_outage_s']:.1f} | "
                  f"{row['mean_time_below_poor_s']:.1f} | "
                  f"{row['mean_handover_interruption_s']:.2f} |" for row in linked]
    comparison = oda_vs_equal_k_grid(records, rows)
    if comparison:
        lines += [
            "", "## Online VQ learners vs grids: the budget nearest in K, and the same K_max", "",
            "IQM(learner) - IQM(grid) of the per-seed mean full returns, 95 % bootstrap CI "
            "(seeds of each method resampled independently); an interval that excludes 0 "
            "is a difference at that level. `X_K<n>` rows are learner X with K_max = n "
            "against grid_K<n>.", "",
            "| scenario | learner | K | grid | grid K | basis | IQM difference [95 % CI] | "
            "learner success | grid success | seeds (learner / grid) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for c in comparison:
            lines.append(
                f"| {c['scenario']} | {c['learner']} | {c['oda_K']:.0f} | {c['grid']} | "
                f"{c['grid_K']:.0f} | {c['basis']} | "
                f"{c['difference']:+.1f} [{c['ci_low']:+.1f}, {c['ci_high']:+.1f}] | "
                f"{c['oda_success']:.2f} | {c['grid_success']:.2f} | "
                f"{c['oda_seeds']} / {c['grid_seeds']} |")
    atomic_write_text(out / "results.md", "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------- figures
def _stored_tracks(out: Path, record: dict, n: int):
    from camp_mujoco.experiments.evaluation import TRAJECTORIES, load_trajectories

    path = Path(out) / "work" / record["key"] / TRAJECTORIES
    if not path.is_file():
        return None
    return load_trajectories(path)[1][:n]


def write_figures(records: list[dict], out: Path) -> list[Path]:
    """The figures listed in the module docstring."""
    plt = pyplot()
    written = []
    by_scenario: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        by_scenario[r["scenario"]].append(r)
    for scenario, runs in by_scenario.items():
        name = scenario_label(scenario)  # a TOML path's stem: file names stay in --out
        fig, ax = plt.subplots(figsize=(7, 4))
        curves: dict[str, list] = defaultdict(list)
        for r in runs:
            if r.get("curve"):
                curves[r["label"]].append(r["curve"])
        for label, group in sorted(curves.items()):
            n = min(len(c) for c in group)
            episodes = np.array([float(group[0][i]["episode"]) for i in range(n)])
            values = np.array([[float(c[i]["eval_mean_full_return"]) for i in range(n)]
                               for c in group])
            mean = values.mean(0)
            half = (1.96 * values.std(0, ddof=1) / math.sqrt(len(values))
                    if len(values) > 1 else np.zeros_like(mean))
            ax.plot(episodes, mean, label=label)
            ax.fill_between(episodes, mean - half, mean + half, alpha=0.2)
        for r in runs:
            if r["method"] in PLANNERS:
                ax.axhline(r["summary"]["mean_full_return"], ls="--", lw=1,
                           label=r["method"], color="k" if r["method"] == "oracle" else "gray")
        ax.set_xlabel("training episodes")
        ax.set_ylabel("greedy mean full return")
        ax.set_title(f"{name}: learning curves (mean, 95 % CI over seeds)")
        ax.legend(fontsize=7)
        written.append(save_figure(fig, out / f"curves_{name}.png", plt))
        for learner in CODEBOOK_LEARNERS:
            ks = [r for r in runs if r["label"] == learner and r.get("curve")]
            if not ks:
                continue
            fig, ax = plt.subplots(figsize=(6, 3.5))
            for r in ks:
                ax.plot([float(c["episode"]) for c in r["curve"]],
                        [float(c["K"]) for c in r["curve"]], alpha=0.7)
            ax.set_xlabel("training episodes")
            ax.set_ylabel("codevectors K")
            ax.set_title(f"{name}: {learner} codevectors over training (one line per seed)")
            written.append(save_figure(fig, out / f"{learner}_K_{name}.png", plt))
        written += _trajectory_and_voronoi_figures(scenario, runs, Path(out), plt)
    return written


def _trajectory_and_voronoi_figures(scenario: str, runs: list[dict], out: Path, plt) -> list[Path]:
    """Greedy trajectories of the lowest seed of every method (seed 0 unless the benchmark
    set ``first_seed``) from the first three evaluation starts (stored by the runs), over
    the RSRP map; and ODA's codevectors with Voronoi cells and greedy actions."""
    import gymnasium as gym

    from camp_mujoco.agents import HybridQAgent

    name = scenario_label(scenario)
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario)
    u = env.unwrapped
    first = {}
    for r in runs:
        if r["label"] not in first or r["seed"] < first[r["label"]]["seed"]:
            first[r["label"]] = r
    tracks = {}
    for r in first.values():
        stored = _stored_tracks(out, r, 3)
        if stored is None:
            print(f"{name}/{r['label']}: no stored trajectories in work/{r['key']}; "
                  "not drawn")
            continue
        tracks[r["label"]] = stored
    fig, ax = plt.subplots(figsize=(6.5, 6.5 * u.layout.depth / u.layout.width + 0.5))
    draw_map(ax, env, plt)
    if tracks:
        draw_tracks(ax, tracks)
    seeds = sorted({r["seed"] for r in first.values() if r["method"] not in PLANNERS})
    ax.set_title(f"{name}: greedy trajectories from the same starts "
                 f"(seed {', '.join(map(str, seeds)) or 0})")
    paths = [save_figure(fig, out / f"trajectories_{name}.png", plt)]

    for learner in CODEBOOK_LEARNERS:
        run = first.get(learner)
        agent_path = out / "work" / run["key"] / "agent.npz" if run else None
        if agent_path is not None and agent_path.is_file():
            agent = HybridQAgent.load(agent_path)
            paths.append(codebook_figure(
                agent, env, out / f"{learner}_voronoi_{name}.png", plt,
                f"{name}: {learner} codevectors (K = {agent.quantizer.K}), Voronoi cells, "
                "greedy actions"))
    env.close()
    return paths


# ---------------------------------------------------------------------------- the command
def run_benchmark(scenarios, methods, *, seeds: int = 10, episodes: int = 400,
                  eval_starts: int = 10, reward_variants: bool = False, overrides=(),
                  backend: str = "process", workers: int | None = None,
                  out: str | os.PathLike = DEFAULT_OUT, figures: bool = True,
                  command: str = "camp benchmark", progress: bool | None = None,
                  report_only: bool = False,
                  deep_rl_steps: int = DEFAULT_DEEP_RL_STEPS, n_envs: int = 1,
                  first_seed: int = 0) -> dict:
    """Build the specs, run the sweep (resuming), aggregate, write tables and figures.

    Everything is validated before any run starts or any file is written. Returns
    ``{"specs", "computed", "skipped", "records", "rows", "figures"}``.
    """
    from camp_mujoco.scenario import load_scenario

    for scenario in scenarios:
        load_scenario(scenario)  # ScenarioError names an unknown or malformed one
    specs = build_specs(scenarios, methods, seeds, episodes, eval_starts, reward_variants,
                        overrides, deep_rl_steps, n_envs, first_seed)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: exists and is not a directory")
    if report_only:  # tables and figures from the runs already stored, none computed
        records = load_results(out, specs)
        stored = {r["key"] for r in records}
        result = {"computed": [], "skipped": sorted(stored), "results": records,
                  "missing": [s.key for s in specs if s.key not in stored]}
        if not records:
            raise SweepError(f"--report-only: none of the {len(specs)} runs is stored in {out}")
    else:
        result = run_sweep(specs, out, backend=backend, workers=workers, progress=progress)
        result["missing"] = []
        records = result["results"]
    attach_training_info(records, out)
    rows = aggregate(records)
    write_tables(records, rows, out, command)
    written = write_figures(records, out) if figures else []
    return {"specs": specs, "computed": result["computed"], "skipped": result["skipped"],
            "missing": result["missing"], "records": records, "rows": rows, "figures": written}
