"""Q-ODA against grid Q-learning, SVQ, SOM and the map-aware planners, on every scenario.

    python benchmarks/grid_vs_oda.py [--scenarios a,b] [--seeds 10] [--episodes 400]
        [--methods grid_K49,grid_K121,grid_K400,svq,som,oda,astar,oracle]
        [--reward-variants] [--backend process|ray|serial] [--workers N]
        [--out benchmarks/results/grid_vs_oda]

Every run is a `RunSpec` executed by `camp_mujoco.experiments.sweep` (one result file per
run, keyed by the spec, so an interrupted sweep resumes where it stopped). Learners are
trained on the kinematic env with the shipped configs (grid bounds and budgets adapted to
each hall) and evaluated greedily on the same seeded starts as the planners; every method
is scored with the thesis's full reward (all terms weighted 1). ``--reward-variants`` adds
Q-ODA trained with the motion-only and motion + signal rewards (thesis Fig. 5.13 / 5.15),
still scored with the full reward.

Outputs in ``--out``: ``runs/`` (one JSON per run), ``work/`` (training artefacts),
``results.csv`` (every run), ``results.md`` (IQM over seeds of the per-seed mean full
return with 95 % bootstrap CIs, success rates, fraction of the oracle's return, ODA vs grid
at equal K) and, with matplotlib installed, figures: ``curves_<scenario>.png`` (learning
curves with CI bands), ``trajectories_<scenario>.png`` (each method from the same starts
over the RSRP map), ``oda_voronoi_<scenario>.png`` (ODA codevectors, Voronoi cells and
greedy actions), ``oda_K.png`` (codevectors over training).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import shlex
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from camp_mujoco.experiments.metrics import iqm_ci  # noqa: E402
from camp_mujoco.experiments.sweep import RunSpec, run_sweep  # noqa: E402
from camp_mujoco.io.atomic import atomic_write_bytes, atomic_write_text  # noqa: E402
from camp_mujoco.scenario import list_scenarios, load_scenario  # noqa: E402

from _machine import machine_line  # noqa: E402

METHODS = ("grid_K49", "grid_K121", "grid_K400", "svq", "som", "oda", "astar", "oracle")
GRID_BINS = {"grid_K49": 7, "grid_K121": 11, "grid_K400": 20}
REWARD_VARIANTS = {"oda_motion": [1.0, 0.0, 0.0], "oda_motion_signal": [1.0, 1.0, 0.0]}
PLANNER_METHODS = ("astar", "oracle")


def _bounds_overrides(method: str, scenario: str) -> list[str]:
    """Grid-like quantizers span the hall of the scenario."""
    layout = load_scenario(scenario).layout
    if method.startswith("grid") or method in ("svq", "som"):
        return ["quantizer.params.low=[0.0, 0.0]",
                f"quantizer.params.high=[{layout.width}, {layout.depth}]"]
    return []


def build_specs(scenarios, methods, seeds: int, episodes: int, eval_starts: int,
                reward_variants: bool) -> list[RunSpec]:
    training = [f"training.episodes={episodes}", f"training.eval_every={max(1, episodes // 8)}",
                f"training.checkpoint_every={max(1, episodes // 4)}",
                f"training.eval_starts={eval_starts}"]
    specs = []
    for scenario in scenarios:
        for method in methods:
            if method in PLANNER_METHODS:  # the same evaluation starts as the learners
                specs.append(RunSpec(method, scenario, 0,
                                     (f"training.eval_starts={eval_starts}",), method))
                continue
            config = "grid" if method.startswith("grid") else method
            extra = _bounds_overrides(method, scenario)
            if method in GRID_BINS:
                b = GRID_BINS[method]
                extra.append(f"quantizer.params.bins=[{b}, {b}]")
            for seed in range(seeds):
                specs.append(RunSpec(config, scenario, seed, tuple(training + extra), method))
        if reward_variants and "oda" in methods:
            for label, weights in REWARD_VARIANTS.items():
                for seed in range(seeds):
                    specs.append(RunSpec("oda", scenario, seed,
                                         tuple(training + [f"env.reward_weights={weights}"]),
                                         label))
    return specs


def aggregate(records: list[dict]) -> list[dict]:
    """One row per (scenario, label): IQM over seeds of each seed's mean full return, with
    a 95 % bootstrap CI, mean success rate and mean final K."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in records:
        groups[(r["scenario"], r["label"] or r["method"])].append(r)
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
        })
    oracle = {r["scenario"]: r["iqm_full_return"] for r in rows if r["method"] == "oracle"}
    for row in rows:
        ref = oracle.get(row["scenario"])
        row["fraction_of_oracle"] = (row["iqm_full_return"] / ref
                                     if ref not in (None, 0) else float("nan"))
    return rows


def _final_k(runs: list[dict]) -> float:
    ks = [r.get("final_K") for r in runs if r.get("final_K") is not None]
    return float(np.mean(ks)) if ks else float("nan")


def _attach_training_info(records: list[dict], out: Path) -> None:
    """Final K and the learning curve of each learner run, from its work directory."""
    for r in records:
        curve = out / "work" / r["key"] / "curve.csv"
        if curve.is_file():
            with open(curve) as f:
                rows = list(csv.DictReader(f))
            r["curve"] = rows
            if rows:
                r["final_K"] = float(rows[-1]["K"])


def write_tables(records: list[dict], rows: list[dict], out: Path, command: str) -> None:
    buf = io.StringIO()
    fields = ["key", "scenario", "label", "method", "seed", "success_rate", "mean_full_return",
              "iqm_full_return", "collision_rate", "mean_decisions", "mean_relative_path_length",
              "mean_rsrp_dbm", "mean_time_below_poor_s", "mean_handovers", "final_K", "wall_s"]
    writer = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    writer.writeheader()
    for r in records:
        writer.writerow({**r, **r["summary"], "final_K": r.get("final_K", "")})
    atomic_write_text(out / "results.csv", buf.getvalue())

    lines = [
        "# Q-ODA vs grid Q-learning vs map-aware planners (full reward)", "",
        f"Command: `{command}`", "",
        f"Machine: {machine_line()}.", "",
        "IQM over seeds of each seed's mean full return on the fixed evaluation starts, "
        "with 95 % percentile-bootstrap CIs; success rate averaged over seeds; K = final "
        "number of codevectors (table rows for grids). Planners are deterministic (one row).",
        "",
        "| scenario | method | seeds | K | IQM full return [95 % CI] | fraction of oracle | "
        "success | handovers | mean RSRP [dBm] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        k = "-" if math.isnan(row["K"]) else f"{row['K']:.0f}"
        frac = "-" if math.isnan(row["fraction_of_oracle"]) else f"{row['fraction_of_oracle']:.2f}"
        lines.append(
            f"| {row['scenario']} | {row['method']} | {row['seeds']} | {k} | "
            f"{row['iqm_full_return']:.1f} [{row['ci_low']:.1f}, {row['ci_high']:.1f}] | "
            f"{frac} | {row['success_rate']:.2f} | {row['mean_handovers']:.2f} | "
            f"{row['mean_rsrp_dbm']:.1f} |")
    atomic_write_text(out / "results.md", "\n".join(lines) + "\n")


def write_figures(records: list[dict], out: Path) -> list[Path]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed (pip install 'camp-mujoco[plot]'): no figures")
        return []
    written = []
    by_scenario: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        by_scenario[r["scenario"]].append(r)
    for scenario, runs in by_scenario.items():
        fig, ax = plt.subplots(figsize=(7, 4))
        curves: dict[str, list] = defaultdict(list)
        for r in runs:
            if r.get("curve"):
                curves[r["label"]].append(r["curve"])
        for label, group in sorted(curves.items()):
            n = min(len(c) for c in group)
            episodes = np.array([float(c[i]["episode"]) for c in group[:1] for i in range(n)])
            values = np.array([[float(c[i]["eval_mean_full_return"]) for i in range(n)]
                               for c in group])
            mean = values.mean(0)
            half = (1.96 * values.std(0, ddof=1) / math.sqrt(len(values))
                    if len(values) > 1 else np.zeros_like(mean))
            ax.plot(episodes, mean, label=label)
            ax.fill_between(episodes, mean - half, mean + half, alpha=0.2)
        for r in runs:
            if r["method"] in PLANNER_METHODS:
                ax.axhline(r["summary"]["mean_full_return"], ls="--", lw=1,
                           label=r["method"], color="k" if r["method"] == "oracle" else "gray")
        ax.set_xlabel("training episodes")
        ax.set_ylabel("greedy mean full return")
        ax.set_title(f"{scenario}: learning curves (mean, 95 % CI over seeds)")
        ax.legend(fontsize=7)
        written.append(_save(fig, out / f"curves_{scenario}.png", plt))
        ks = [r for r in runs if r["label"] == "oda" and r.get("curve")]
        if ks:
            fig, ax = plt.subplots(figsize=(6, 3.5))
            for r in ks:
                ax.plot([float(c["episode"]) for c in r["curve"]],
                        [float(c["K"]) for c in r["curve"]], alpha=0.7)
            ax.set_xlabel("training episodes")
            ax.set_ylabel("codevectors K")
            ax.set_title(f"{scenario}: ODA codevectors over training (one line per seed)")
            written.append(_save(fig, out / f"oda_K_{scenario}.png", plt))
        written += _trajectory_and_voronoi_figures(scenario, runs, out, plt)
    return written


def _save(fig, path: Path, plt) -> Path:
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def _trajectory_and_voronoi_figures(scenario: str, runs: list[dict], out: Path, plt) -> list[Path]:
    """Greedy trajectories of seed 0 of every method from the first three evaluation
    starts, over the RSRP map; and ODA's codevectors with Voronoi cells and greedy actions."""
    import gymnasium as gym

    import camp_mujoco  # noqa: F401
    from camp_mujoco.agents import HybridQAgent
    from camp_mujoco.experiments.evaluation import evaluation_starts, run_episode
    from camp_mujoco.experiments.sweep import planner_policy

    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario)
    u = env.unwrapped
    rm = u.radio_map
    extent = rm.extent
    starts = evaluation_starts(env, 3, 12345)
    fig, ax = plt.subplots(figsize=(6.5, 6.5 * u.layout.depth / u.layout.width + 0.5))
    ax.imshow(rm.serving_rsrp_dbm, origin="lower", extent=extent, cmap="turbo",
              vmin=-115, vmax=-65)
    for box in u.layout.obstacles:
        ax.add_patch(plt.Rectangle((box.xmin, box.ymin), box.width, box.depth, color="0.3"))
    ax.plot(*u.layout.goal.xy, "w*", ms=14)
    colors = plt.cm.tab10.colors
    shown = {}
    for r in runs:
        if r["seed"] != 0 or r["label"] in shown:
            continue
        if r["method"] in PLANNER_METHODS:
            policy = planner_policy(r["method"], env)
        else:
            agent_path = out / "work" / r["key"] / "agent.npz"
            if not agent_path.is_file():
                continue
            policy = HybridQAgent.load(agent_path).greedy_action
        color = colors[len(shown) % len(colors)]
        shown[r["label"]] = color
        for start in starts:
            _, trail = run_episode(env, policy, start)
            ax.plot(trail[:, 0], trail[:, 1], color=color, lw=1.5)
    for label, color in shown.items():
        ax.plot([], [], color=color, label=label)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"{scenario}: greedy trajectories from the same starts")
    paths = [_save(fig, out / f"trajectories_{scenario}.png", plt)]

    oda = [r for r in runs if r["label"] == "oda" and r["seed"] == 0]
    agent_path = out / "work" / oda[0]["key"] / "agent.npz" if oda else None
    if agent_path is not None and agent_path.is_file():
        agent = HybridQAgent.load(agent_path)
        mu = agent.quantizer.codevectors
        xx, yy = np.meshgrid(np.linspace(0, u.layout.width, 200),
                             np.linspace(0, u.layout.depth, 200))
        cells = agent.quantizer.assign(np.stack([xx.ravel(), yy.ravel()], 1))
        fig, ax = plt.subplots(figsize=(6.5, 6.5 * u.layout.depth / u.layout.width + 0.5))
        ax.imshow(rm.serving_rsrp_dbm, origin="lower", extent=extent, cmap="turbo",
                  vmin=-115, vmax=-65, alpha=0.6)
        ax.contour(xx, yy, np.asarray(cells).reshape(xx.shape), levels=len(mu), colors="k",
                   linewidths=0.4)
        best = agent.q_table.argmax(1)
        ax.quiver(mu[:, 0], mu[:, 1], np.cos(best * math.pi / 4), np.sin(best * math.pi / 4),
                  color="w", scale=30)
        ax.plot(mu[:, 0], mu[:, 1], "k.", ms=4)
        ax.set_title(f"{scenario}: ODA codevectors (K = {len(mu)}), Voronoi cells, greedy "
                     "actions")
        paths.append(_save(fig, out / f"oda_voronoi_{scenario}.png", plt))
    env.close()
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default=",".join(list_scenarios()),
                        help="comma-separated scenario names (default: all shipped)")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help=f"comma-separated, from {', '.join(METHODS)}")
    parser.add_argument("--seeds", type=int, default=10, help="seeds per learner (>= 10 for claims)")
    parser.add_argument("--episodes", type=int, default=400, help="training episodes per run")
    parser.add_argument("--eval-starts", type=int, default=10, help="fixed evaluation starts")
    parser.add_argument("--reward-variants", action="store_true",
                        help="also train ODA on the motion-only and motion+signal rewards")
    parser.add_argument("--backend", default="process", choices=("serial", "process", "ray"))
    parser.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "grid_vs_oda"))
    args = parser.parse_args(argv)
    scenarios = [s for s in args.scenarios.split(",") if s]
    methods = [m for m in args.methods.split(",") if m]
    unknown = set(methods) - set(METHODS)
    if unknown:
        parser.error(f"unknown methods {sorted(unknown)}; known: {', '.join(METHODS)}")
    for s in scenarios:
        load_scenario(s)  # raises ScenarioError on unknown names
    specs = build_specs(scenarios, methods, args.seeds, args.episodes, args.eval_starts,
                        args.reward_variants)
    out = Path(args.out)
    result = run_sweep(specs, out, backend=args.backend, workers=args.workers)
    print(f"{len(result['computed'])} runs computed, {len(result['skipped'])} reused")
    records = result["results"]
    _attach_training_info(records, out)
    rows = aggregate(records)
    command = "python benchmarks/grid_vs_oda.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    write_tables(records, rows, out, command.strip())
    if not args.no_figures:
        for path in write_figures(records, out):
            print(f"wrote {path}")
    print(f"wrote {out / 'results.md'} and {out / 'results.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
