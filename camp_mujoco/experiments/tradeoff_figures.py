"""Figures of the communication trade-off (`experiments.tradeoff` records); matplotlib is
the optional ``plot`` extra and is imported only here, lazily.

- ``pareto_<scenario>.png``: mean travel time [s] (learners: of their arrivals) against mean RSRP [dBm], 5th-percentile
  throughput [Mbit/s] and handovers per episode, one marker per oracle point (colour: beta,
  shape: gamma), the Pareto front of time against each link metric (over the oracle points
  and A* whose every start reached the goal; hollow markers: some start failed), A* and the
  learners' points (mean over seeds, 95 % CI bars).
- ``trajectories_<scenario>.png``: the routes of A* and of the oracle at several weights
  from the same evaluation starts over the serving-RSRP map (the thesis's Fig. 5.13
  analogue for the oracle).
- ``learner_trajectories_<scenario>.png``: the same for the learners, one row per learner
  and one column per reward variant it was trained on (motion, motion + signal, full):
  training seed 0's greedy routes from the same starts (the Fig. 5.13 analogue itself).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from camp_mujoco.experiments.tradeoff import learner_tracks, pareto_front

__all__ = ["write_figures", "check_figures", "pareto_figure", "trajectory_figure",
           "trajectory_panels", "missing_trajectories", "learner_trajectory_figure", "FIGURES",
           "TRAJECTORY_WEIGHTS", "VARIANT_ORDER"]

#: The figures `write_figures` can draw (``benchmarks/tradeoff.py --figures``).
FIGURES = ("pareto", "trajectories", "learner_trajectories")
#: (beta, gamma) of the oracle panels of the trajectory figure.
TRAJECTORY_WEIGHTS = ((0.0, 0.0), (0.0, 10.0), (10.0, 0.0), (10.0, 10.0), (100.0, 0.0))
_MARKERS = {0.0: "o", 1.0: "s", 3.0: "^", 10.0: "D"}
_PANELS = (("mean_rsrp_dbm", "mean RSRP [dBm]", True),
           ("mean_p5_throughput_mbps", "5th-percentile throughput [Mbit/s]", True),
           ("mean_handovers", "handovers per episode", False))
_LEARNER_STYLE = {"motion": "v", "motion+signal": "P", "full": "X"}
#: Column order of the learner trajectory figure.
VARIANT_ORDER = ("motion", "motion+signal", "full")
#: The learners' value of each panel: over their arrivals (`tradeoff.ARRIVAL_FIELDS`).
_ARRIVALS = {"mean_rsrp_dbm": "arrivals_mean_rsrp_dbm",
             "mean_p5_throughput_mbps": "arrivals_p5_throughput_mbps",
             "mean_handovers": "arrivals_handovers"}


def _complete(record: dict) -> bool:
    return record["summary"]["success_rate"] == 1.0


def pareto_figure(records: list[dict], scenario: str, path: Path, plt,
                  learners: list[dict] = ()) -> Path:
    """The Pareto figure of one scenario (see the module docstring)."""
    from matplotlib import colors

    from camp_mujoco.experiments.figures import save_figure

    oracle = [r for r in records if r["method"] == "oracle" and r["scenario"] == scenario]
    astar = [r for r in records if r["method"] == "astar" and r["scenario"] == scenario]
    betas = sorted({r["beta"] for r in oracle})
    norm = colors.SymLogNorm(linthresh=1.0, vmin=0.0, vmax=max(betas + [1.0]))
    cmap = plt.get_cmap("viridis")
    fig, all_axes = plt.subplots(1, 4, figsize=(19, 4.8),
                                 gridspec_kw={"width_ratios": [1, 1, 1, 0.55]})
    axes, legend_ax = all_axes[:3], all_axes[3]
    for ax, (key, label, higher) in zip(axes, _PANELS):
        done = [r for r in oracle + astar if _complete(r)]
        t = [r["summary"]["mean_time_s"] for r in done]
        q = [r["summary"][key] for r in done]
        front = pareto_front(t, q if higher else [-v for v in q])
        if len(front):
            ax.step([t[i] for i in front], [q[i] for i in front], where="post", color="0.6",
                    lw=1, zorder=1, label="Pareto front (oracle points and A*)")
        for r in oracle:
            s = r["summary"]
            face = cmap(norm(r["beta"])) if _complete(r) else "none"
            ax.scatter(s["mean_time_s"], s[key], marker=_MARKERS.get(r["gamma"], "o"),
                       facecolor=face, edgecolor=cmap(norm(r["beta"])), s=40, zorder=2)
        for r in astar:
            ax.scatter(r["summary"]["mean_time_s"], r["summary"][key], marker="*", s=160,
                       color="k", zorder=3, label="A* (network-blind)")
        for p in (p for p in learners if p["scenario"] == scenario):
            t_mean, q_key = p["mean_success_time_s"], _ARRIVALS[key]
            lo_t, hi_t = p["mean_success_time_s_ci"]
            lo_q, hi_q = p[f"{q_key}_ci"]
            if not (np.isfinite(t_mean) and np.isfinite(p[q_key])):
                continue  # e.g. throughput of runs stored before the link metrics
            ax.errorbar(t_mean, p[q_key], xerr=[[t_mean - lo_t], [hi_t - t_mean]],
                        yerr=[[p[q_key] - lo_q], [hi_q - p[q_key]]],
                        marker=_LEARNER_STYLE.get(p["variant"], "x"), ms=8, capsize=2,
                        color="tab:red" if p["label"].startswith("voda") else "tab:orange",
                        ls="none", zorder=4,
                        label=f"{p['label']} ({p['variant']}, {p['seeds']} seeds, "
                              f"success {p['success_rate']:.2f})")
        ax.set_xlabel("mean travel time [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for g, m in _MARKERS.items():  # legend entries for gamma's shapes
        axes[0].scatter([], [], marker=m, facecolor="none", edgecolor="k", label=f"gamma = {g:g}")
    axes[0].scatter([], [], marker="o", facecolor="none", edgecolor="0.5",
                    label="hollow: some starts fail")
    handles, labels = axes[0].get_legend_handles_labels()
    extra = axes[2].get_legend_handles_labels()
    seen = dict(zip(labels, handles))
    for h, lab in zip(*extra):
        seen.setdefault(lab, h)
    legend_ax.axis("off")
    legend_ax.legend(seen.values(), seen.keys(), fontsize=7, loc="center left")
    bar = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes[-1], pad=0.02)
    bar.set_label("signal weight beta")
    bar.set_ticks(betas)
    fig.suptitle(f"{scenario}: the oracle over reward weights (1, beta, gamma) and A*, means "
                 "over the 10 fixed starts; learners: mean over seeds of their arrivals, 95 % "
                 "CI", fontsize=10)
    buf_path = save_figure(fig, path, plt)
    return buf_path


def trajectory_panels(records: list[dict], scenario: str) -> list[dict]:
    """The records drawn in ``scenario``'s trajectory figure: A*, then the oracle at each
    of `TRAJECTORY_WEIGHTS` that is stored."""
    by_weights = {(r["beta"], r["gamma"]): r for r in records
                  if r["scenario"] == scenario and r["method"] == "oracle"}
    panels = [r for r in records if r["scenario"] == scenario and r["method"] == "astar"]
    return panels + [by_weights[w] for w in TRAJECTORY_WEIGHTS if w in by_weights]


def missing_trajectories(records: list[dict], scenario: str, out) -> list[str]:
    """Keys of ``scenario``'s trajectory panels whose ``work/<key>/`` trajectories are not
    stored under ``out`` (``benchmarks/tradeoff.py --retrace`` re-runs them)."""
    from camp_mujoco.experiments.evaluation import TRAJECTORIES

    return [r["key"] for r in trajectory_panels(records, scenario)
            if not (Path(out) / "work" / r["key"] / TRAJECTORIES).is_file()]


def trajectory_figure(records: list[dict], scenario: str, out: Path, plt,
                      n_starts: int = 5) -> Path | None:
    """A* and the oracle at `TRAJECTORY_WEIGHTS` from the first ``n_starts`` starts.

    None (and nothing written, so a figure drawn earlier is kept) when there is no panel or
    some panel's trajectories are not stored (`missing_trajectories`)."""
    import gymnasium as gym

    from camp_mujoco.experiments.evaluation import TRAJECTORIES, load_trajectories
    from camp_mujoco.experiments.figures import draw_map, save_figure
    from camp_mujoco.scenario import scenario_label

    panels = trajectory_panels(records, scenario)
    if not panels or missing_trajectories(records, scenario, out):
        return None
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario)
    layout = env.unwrapped.layout
    cols = 3
    rows = math.ceil(len(panels) / cols)
    aspect = layout.depth / layout.width
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 5 * aspect * rows + 0.6),
                             squeeze=False)
    palette = plt.get_cmap("tab10").colors
    image = None
    for ax, r in zip(axes.ravel(), panels):
        image = draw_map(ax, env, plt)
        _draw_tracks(ax, load_trajectories(out / "work" / r["key"] / TRAJECTORIES)[1][:n_starts],
                     palette)
        s = r["summary"]
        name = ("A*" if r["method"] == "astar"
                else f"oracle beta={r['beta']:g} gamma={r['gamma']:g}")
        ax.set_title(f"{name}: {s['mean_time_s']:.0f} s, {s['mean_rsrp_dbm']:.1f} dBm, "
                     f"{s['mean_handovers']:.1f} HO, success {s['success_rate']:.1f}",
                     fontsize=8)
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    if image is not None:
        fig.colorbar(image, ax=axes[0, -1], pad=0.02).set_label("serving RSRP [dBm]")
    env.close()
    fig.suptitle(f"{scenario}: routes from the same {n_starts} evaluation starts", fontsize=10)
    return save_figure(fig, out / f"trajectories_{scenario_label(scenario)}.png", plt)


def _draw_tracks(ax, tracks, palette) -> None:
    for i, xy in enumerate(tracks):
        ax.plot(xy[:, 0], xy[:, 1], "-", color=palette[i % 10], lw=1.3)
        ax.plot(*xy[0], "o", color=palette[i % 10], ms=4)


def learner_trajectory_figure(routes: list[dict], scenario: str, out: Path, plt) -> Path | None:
    """Seed 0's routes of each learner (rows) under each reward variant (columns), from
    `tradeoff.learner_tracks`; None when no learner run left trajectories."""
    import gymnasium as gym

    from camp_mujoco.experiments.figures import draw_map, save_figure
    from camp_mujoco.scenario import scenario_label

    if not routes:
        return None
    labels = list(dict.fromkeys(r["label"] for r in routes))
    variants = [v for v in VARIANT_ORDER if any(r["variant"] == v for r in routes)]
    variants += sorted({r["variant"] for r in routes} - set(variants))
    by_cell = {(r["label"], r["variant"]): r for r in routes}
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario)
    layout = env.unwrapped.layout
    aspect = layout.depth / layout.width
    fig, axes = plt.subplots(len(labels), len(variants),
                             figsize=(5 * len(variants), 5 * aspect * len(labels) + 0.6),
                             squeeze=False)
    palette = plt.get_cmap("tab10").colors
    for i, label in enumerate(labels):
        for j, variant in enumerate(variants):
            ax = axes[i, j]
            route = by_cell.get((label, variant))
            if route is None:
                ax.axis("off")
                continue
            draw_map(ax, env, plt)
            _draw_tracks(ax, route["tracks"], palette)
            s = route["summary"]
            ax.set_title(f"{label}, {variant} reward: {s['mean_time_s']:.0f} s, "
                         f"{s['mean_rsrp_dbm']:.1f} dBm, {s['mean_handovers']:.1f} HO, "
                         f"success {s['success_rate']:.1f}", fontsize=8)
    env.close()
    fig.suptitle(f"{scenario}: learners trained on each reward variant (training seed 0), "
                 "greedy routes from the same evaluation starts over the serving-RSRP map\n"
                 "(colour scale as in trajectories_*.png); titles: means over all 10 starts "
                 "(a failed start counts 3000 s), scored with the full reward", fontsize=9)
    return save_figure(fig, out / f"learner_trajectories_{scenario_label(scenario)}.png", plt)


def check_figures(names: Sequence[str]) -> list[str]:
    """``names`` as a list if each is one of `FIGURES`, else ValueError naming the others."""
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figures {unknown}; known: {', '.join(FIGURES)}")
    return list(names)


def write_figures(records: list[dict], out, learners: list[dict] = (),
                  figures: Sequence[str] = FIGURES) -> list[Path]:
    """The ``figures`` (names from `FIGURES`) for every scenario of ``records``; a figure
    without its data (no panel, or trajectories not stored) is not written."""
    from camp_mujoco.experiments.figures import pyplot
    from camp_mujoco.scenario import scenario_label

    figures = check_figures(figures)
    plt = pyplot()
    out = Path(out)
    written = []
    for scenario in dict.fromkeys(r["scenario"] for r in records):
        name = scenario_label(scenario)
        paths = []
        if "pareto" in figures:
            paths.append(pareto_figure(records, scenario, out / f"pareto_{name}.png", plt,
                                       list(learners)))
        if "trajectories" in figures:
            paths.append(trajectory_figure(records, scenario, out, plt))
        if "learner_trajectories" in figures:
            paths.append(learner_trajectory_figure(learner_tracks(list(learners), scenario),
                                                   scenario, out, plt))
        written += [p for p in paths if p is not None]
    return written
