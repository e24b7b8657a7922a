"""Drawing helpers of the report and benchmark figures (matplotlib, a core dependency,
on the non-interactive Agg backend); every figure is written as a PNG atomically.

Coordinates are map metres (x east, y north, origin bottom-left); RSRP in dBm.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from camp_mujoco.files.atomic import atomic_write_bytes

__all__ = ["pyplot", "save_figure", "draw_map", "draw_tracks", "codebook_figure",
           "main_job_figures"]


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path, plt) -> Path:
    """Write ``fig`` as a PNG atomically and close it."""
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def draw_map(ax, env, plt, alpha: float = 1.0):
    """Serving-cell RSRP heatmap, racks, goal and start region of ``env``'s scenario."""
    u = env.unwrapped
    image = ax.imshow(u.radio_map.serving_rsrp_dbm, origin="lower", extent=u.radio_map.extent,
                      cmap="turbo", vmin=-115, vmax=-65, alpha=alpha)
    for box in u.layout.obstacles:
        ax.add_patch(plt.Rectangle((box.xmin, box.ymin), box.width, box.depth, color="0.3"))
    region = u.layout.start_region
    ax.add_patch(plt.Rectangle((region.xmin, region.ymin), region.xmax - region.xmin,
                               region.ymax - region.ymin, fill=False, ec="w", lw=1))
    goal = u.layout.goal
    ax.add_patch(plt.Circle(goal.xy, goal.tolerance, fill=False, ec="w", lw=1.5))
    ax.plot(*goal.xy, "w*", ms=12)
    ax.set_xlim(0, u.layout.width)
    ax.set_ylim(0, u.layout.depth)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return image


def draw_tracks(ax, tracks: dict, colors=None, styles=None) -> None:
    """``tracks``: label -> list of (N, 2) trajectories, one colour per label."""
    import matplotlib

    palette = colors or matplotlib.colormaps["tab10"].colors
    for i, (label, trajectories) in enumerate(tracks.items()):
        color = palette[i % len(palette)]
        style = (styles or {}).get(label, "-")
        for j, xy in enumerate(trajectories):
            xy = np.asarray(xy, float)
            ax.plot(xy[:, 0], xy[:, 1], style, color=color, lw=1.5,
                    label=label if j == 0 else None)
            ax.plot(*xy[0], "o", color=color, ms=4)
    ax.legend(fontsize=7, loc="upper left")


def codebook_figure(agent, env, path: Path, plt, title: str) -> Path:
    """The agent's codevectors with their Voronoi cells and greedy actions (arrows) over
    the RSRP map (the thesis's explainability figure)."""
    u = env.unwrapped
    mu = agent.state_codevectors  # in metres, whatever the agent's feature map
    xx, yy = np.meshgrid(np.linspace(0, u.layout.width, 300), np.linspace(0, u.layout.depth, 300))
    cells = agent.cells_of(np.stack([xx.ravel(), yy.ravel()], 1)).reshape(xx.shape)
    edges = np.zeros(cells.shape, bool)
    edges[:, 1:] |= cells[:, 1:] != cells[:, :-1]
    edges[1:, :] |= cells[1:, :] != cells[:-1, :]
    fig, ax = plt.subplots(figsize=(6.5, 6.5 * u.layout.depth / u.layout.width + 0.5))
    draw_map(ax, env, plt, alpha=0.6)
    ax.imshow(np.ma.masked_where(~edges, edges), origin="lower", extent=(0, u.layout.width, 0,
              u.layout.depth), cmap="gray_r", vmin=0, vmax=1, interpolation="nearest")
    best = np.asarray(agent.policy_table).argmax(1)  # the greedy policy's table
    ax.quiver(mu[:, 0], mu[:, 1], np.cos(best * math.pi / 4), np.sin(best * math.pi / 4),
              color="w", scale=30)
    ax.plot(mu[:, 0], mu[:, 1], "k.", ms=4)
    ax.set_title(title, fontsize=9)
    return save_figure(fig, path, plt)


def main_job_figures(out: Path, scenario: str, specs: dict, agent, rollout: dict | None,
                     primary: str, learners: tuple[str, ...], planners: tuple[str, ...]
                     ) -> list[Path]:
    """The three figures of ``camp run`` in ``out``: ``trajectories.png`` (every method of
    ``specs`` (label -> `RunSpec`) from the first three evaluation starts, stored by its run
    under ``out/work/<key>``, over the RSRP map, and the MuJoCo track of ``rollout`` dashed),
    ``oda_codebook.png`` (``agent``'s codevectors, Voronoi cells and greedy actions) and
    ``curves.png`` (the greedy learning curves of ``learners``, the ``planners``' mean
    returns as lines). Returns the paths written."""
    import csv
    import json

    import gymnasium as gym

    from camp_mujoco.experiments.evaluation import TRAJECTORIES, load_trajectories

    out = Path(out)
    plt = pyplot()
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario)
    u = env.unwrapped
    tracks, styles = {}, {}
    for label, spec in specs.items():
        path = out / "work" / spec.key / TRAJECTORIES
        if path.is_file():
            tracks[label] = load_trajectories(path)[1][:3]
    if rollout is not None and "mujoco" in rollout["backends"]:
        tracks[f"{primary} in MuJoCo (start 1)"] = [np.asarray(rollout["backends"]["mujoco"]["trail_xy"])]
        styles[f"{primary} in MuJoCo (start 1)"] = "--"
    written = []
    fig, ax = plt.subplots(figsize=(7, 7 * u.layout.depth / u.layout.width + 0.4))
    image = draw_map(ax, env, plt)
    fig.colorbar(image, ax=ax, shrink=0.8, label="serving RSRP [dBm]")
    draw_tracks(ax, tracks, styles=styles)
    ax.set_title(f"{scenario}: greedy trajectories from the first evaluation starts", fontsize=9)
    written.append(save_figure(fig, out / "trajectories.png", plt))

    written.append(codebook_figure(
        agent, env, out / "oda_codebook.png", plt,
        f"{scenario}: {primary} codevectors (K = {agent.quantizer.K}), Voronoi cells, "
        "greedy actions"))

    fig, ax = plt.subplots(figsize=(7, 4))
    for label in learners:
        curve = out / "work" / specs[label].key / "curve.csv"
        if curve.is_file():
            with open(curve) as f:
                rows = list(csv.DictReader(f))
            ax.plot([float(r["episode"]) for r in rows],
                    [float(r["eval_mean_full_return"]) for r in rows], "o-", ms=3, label=label)
    for label, color in zip(planners, ("gray", "k")):
        record = json.loads((out / "runs" / f"{specs[label].key}.json").read_text())
        ax.axhline(record["summary"]["mean_full_return"], ls="--", lw=1, color=color, label=label)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("greedy mean full return")
    ax.set_title(f"{scenario}: greedy evaluation during training (fixed starts)", fontsize=9)
    ax.legend(fontsize=7)
    written.append(save_figure(fig, out / "curves.png", plt))
    env.close()
    return written
