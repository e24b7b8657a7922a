"""CartPole study of hybrid Q-learning with grid, SVQ, SOM, ODA and value-aware ODA aggregation.

Reproduces the shape of the thesis's Fig. 5.9 (greedy episode length vs number of
codevectors) on gymnasium CartPole-v1 (500-step episodes). For every configuration and seed:
train for ``--episodes`` episodes, evaluate the greedy policy every ``--eval-every`` episodes
on ``--eval-episodes`` fixed-seed episodes, and finally on ``--final-episodes`` episodes.

Protocol (two disjoint seed sets, ``--seed-set``):

* ``tuning`` (seeds 1000-1009; the first ``--seeds``, default 5): every choice of a
  configuration's parameters is made on these seeds only.
* ``reported`` (seeds 100-109, default all 10): seeds that chose nothing. The table, the
  target line and the figure are built from these rows only. A configuration whose
  ``stage`` in ``configs()`` is "tuning" (a candidate not yet chosen) is refused here.

The CSV keeps the rows of both sets (column ``seed_set``); the Markdown shows the reported
table and, separately and marked as such, the tuning rows that chose the configurations.

Metrics per run: final greedy mean episode length, episodes until the periodic greedy
evaluation first reaches a mean >= 475 (missing if never), final K, wall time, the greedy
curve, K at every evaluation, and for ODA-type quantizers one entry per annealing level
(``levels``: episode:quantizer samples:T:K at each level end) and the episode at which
annealing ended. The summary gives per configuration the mean over seeds with a 95%
t-interval, and how many seeds reach >= 475. Results (Markdown, CSV, PNG) are written
atomically to ``--out-dir`` after every finished run.

    python benchmarks/cartpole_vq.py --episodes 2000 --seed-set reported --resume --workers 2
    python benchmarks/cartpole_vq.py --episodes 2000 --seed-set tuning --configs voda_K64_split --resume
    python benchmarks/cartpole_vq.py --episodes 20 --seeds 2 --out-dir /tmp/cp   # smoke run

Seeding: run (config, seed) uses agent seed ``seed`` and training episode e resets the
environment with seed ``10_000 * seed + e``; evaluation episode i uses ``10**9 + i`` for all
(disjoint from every training episode of both seed sets).
"""

from __future__ import annotations

import argparse
import csv
import io
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from camp_mujoco.experiments.provenance import machine_line  # noqa: E402

from camp_mujoco.agents import HybridQAgent, make_quantizer  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_bytes  # noqa: E402

SOLVED = 475.0
TARGET_K = 100       # the target: greedy mean >= SOLVED with <= TARGET_K codevectors ...
TARGET_SEEDS = 0.7   # ... on at least this fraction of the reported seeds
SEED_SETS = {"tuning": tuple(range(1000, 1010)), "reported": tuple(range(100, 110))}
DEFAULT_SEEDS = {"tuning": 5, "reported": 10}
EVAL_SEED0 = 10**9
# Q-learning settings: thesis §3.6 defaults (gamma 0.99, alpha 0.5, epsilon 1 -> 0.01) with
# faster decays (epsilon 0.99 and alpha 0.995 per episode instead of 0.995 and 0.999) so that
# learning settles within our reduced budget of 1000 episodes; alpha is floored at 0.01.
BASE = dict(gamma=0.99, alpha=0.5, alpha_decay=0.995, alpha_min=0.01, epsilon=1.0,
            epsilon_decay=0.99, epsilon_min=0.01)
# Observation used by every method (thesis §4.1.2): (x_dot, theta, theta_dot) without the cart
# position, each divided by a fixed scale [m/s, rad, rad/s] so the box is about [-1, 1]^3.
SCALE = [3.0, 0.21, 3.5]
ODA = dict(dim=3, T_max=9.0, T_min=1e-3, gamma=0.8, divergence="euclidean", update_mode="batch")


def configs() -> list[dict]:
    """The configurations of the study: name, method, nominal K, quantizer and agent params,
    and ``chosen_on``: where the parameters come from (never the reported seeds)."""
    out = []
    for bins in ([2, 6, 8], [4, 12, 12]):
        out.append(dict(method="grid", K=int(np.prod(bins)),
                        quantizer=dict(low=-1.0, high=1.0, bins=bins),
                        agent=dict(BASE, vq_every=0), chosen_on="hand-made bins (first study, seeds 0-9)"))
    for bins in ([2, 2, 4], [2, 6, 8]):
        # SVQ initialised on the grid, winner update at every step, beta decaying faster than alpha
        out.append(dict(method="svq", K=int(np.prod(bins)),
                        quantizer=dict(dim=3, init="grid", low=-1.0, high=1.0, bins=bins),
                        agent=dict(BASE, vq_every=1, vq_step=0.05, vq_step_decay=0.99),
                        chosen_on="first study (seeds 0-9)"))
    for lat in ([4, 4], [8, 8]):
        # thesis §5.1.1: replay of 32 states per codevector update, an update every 10 steps
        out.append(dict(method="som", K=int(np.prod(lat)),
                        quantizer=dict(dim=3, lattice=lat, init="uniform", low=-1.0, high=1.0,
                                       sigma0=max(lat) / 2.0, sigma_decay=0.9999, sigma_min=0.0),
                        agent=dict(BASE, vq_every=10, vq_step=0.1, vq_step_decay=0.99,
                                   replay_capacity=10_000, replay_batch=0, vq_replay_batch=32),
                        chosen_on="thesis §5.1.1"))
    # ODA: thesis §5.1.1 found an update every other step best; the every-step update was
    # chosen on the first study's seeds 0-9 (not the reported seeds)
    for every, kmaxes in ((2, (16, 64)), (1, (16, 64, 100))):
        for kmax in kmaxes:
            out.append(dict(method="oda", K=kmax, variant="" if every == 2 else "every1",
                            quantizer=dict(ODA, K_max=kmax),
                            agent=dict(BASE, vq_every=every),
                            chosen_on="thesis §5.1.1" if every == 2 else "first study (seeds 0-9)"))
    # Candidates against the early collapse of the ODA codebook (discussion): the quantizer fed
    # from a replay buffer of the last 10k states instead of the correlated online stream, and
    # no pruning. Chosen or rejected on the tuning seeds; "stage": "table" runs on the reported
    # seeds, "tuning" only on the tuning seeds (the script refuses the reported ones).
    out.append(dict(method="oda", K=64, variant="replay", stage="table",
                    quantizer=dict(ODA, K_max=64),
                    agent=dict(BASE, vq_every=2, replay_capacity=10_000, vq_replay_batch=1),
                    chosen_on="tuning seeds 1000-1004 (5/5 >= 475; oda_K64 2/5)"))
    out.append(dict(method="oda", K=64, variant="noprune", stage="tuning",
                    quantizer=dict(ODA, K_max=64, prune_threshold=0.0),
                    agent=dict(BASE, vq_every=2), chosen_on="tuning seeds 1000-1004"))
    # value-aware ODA as shipped for CampNav (camp_mujoco/configs/voda.toml): ODA anneals the
    # first 16 codevectors, then a state farther than novelty_radius (normalised units) from
    # its codevector gets its own, until K_max; value-gated splits, pacing, refinement off
    for radius, stage in ((0.25, "tuning"), (0.4, "table")):
        out.append(dict(method="voda", K=64, variant=f"r{radius:g}", stage=stage,
                        quantizer=dict(ODA, K_max=64, anneal_K_max=16, novelty_radius=radius,
                                       split_test=False, pace=False, refine_every=0),
                        agent=dict(BASE, vq_every=2),
                        chosen_on="tuning seeds 1000-1004 (radius 0.4 over 0.25: mean 273 vs 255)"))
    # value-gated bifurcation: ODA annealing up to K_max in which only cells whose TD errors
    # differ between the two sides of a hyperplane are duplicated (no growth); thresholds in
    # CartPole's units (TD errors of +1-per-step rewards, normalised states)
    out.append(dict(method="voda", K=64, variant="split", stage="tuning",
                    quantizer=dict(ODA, K_max=64, split_test=True, split_min_samples=20, split_min_f=3.0,
                                   split_min_diff=0.2, split_min_size=0.02, novelty_radius=0.0,
                                   pace=False, refine_every=0),
                    agent=dict(BASE, vq_every=2), chosen_on="tuning seeds 1000-1004"))
    for c in out:
        c.setdefault("stage", "table")
        v = c.get("variant", "")
        c["name"] = f"{c['method']}_K{c['K']}" + (f"_{v}" if v else "")
        c["label"] = c["method"].upper() + (f" ({v})" if v else "")
    return out


def make_env():
    """CartPole-v1 observed as (x_dot, theta, theta_dot) / SCALE (float64, shape (3,))."""
    env = gym.make("CartPole-v1")
    scale = np.asarray(SCALE)
    high = np.full(3, np.inf)
    box = gym.spaces.Box(-high, high, dtype=np.float64)
    return gym.wrappers.TransformObservation(env, lambda o: np.asarray(o[1:], dtype=np.float64) / scale, box)


def evaluate(agent: HybridQAgent, env, n: int) -> float:
    lengths = []
    for i in range(n):
        obs, _ = env.reset(seed=EVAL_SEED0 + i)
        steps = 0
        while True:
            obs, _, term, trunc, _ = env.step(agent.greedy_action(obs))
            steps += 1
            if term or trunc:
                break
        lengths.append(steps)
    return float(np.mean(lengths))


def run_one(cfg: dict, seed: int, seed_set: str, episodes: int, eval_every: int, eval_episodes: int,
            final_episodes: int) -> dict:
    env = make_env()
    eval_env = make_env()
    quantizer = make_quantizer(cfg["method"], **cfg["quantizer"])
    agent = HybridQAgent(env.observation_space, env.action_space, quantizer, seed=seed, **cfg["agent"])
    q = agent.quantizer
    t0 = time.perf_counter()
    reached = None
    steps = 0
    curve, k_curve, levels = [], [], []
    done_ep = None
    for ep in range(episodes):
        obs, _ = env.reset(seed=10_000 * seed + ep)
        while True:
            a = agent.act(obs)
            nobs, r, term, trunc, _ = env.step(a)
            agent.observe(obs, a, r, nobs, term)
            obs = nobs
            steps += 1
            if term or trunc:
                break
        agent.end_episode()
        history = getattr(q, "history", None)
        if history is not None:
            for n_samples, temp, k in history[len(levels):]:
                levels.append(f"{ep + 1}:{n_samples}:{temp:.3g}:{k}")
            if done_ep is None and q.done:
                done_ep = ep + 1
        if (ep + 1) % eval_every == 0:
            score = evaluate(agent, eval_env, eval_episodes)
            curve.append(score)
            k_curve.append(q.K)
            if reached is None and score >= SOLVED:
                reached = ep + 1
    final = evaluate(agent, eval_env, final_episodes)
    return dict(config=cfg["name"], method=cfg["method"], K_nominal=cfg["K"], seed_set=seed_set, seed=seed,
                episodes=episodes, final_K=q.K, final_mean_length=final,
                episodes_to_475="" if reached is None else reached,
                train_steps=steps, wall_s=round(time.perf_counter() - t0, 2),
                anneal_done_episode="" if done_ep is None else done_ep,
                curve=" ".join(f"{c:.0f}" for c in curve),
                K_curve=" ".join(str(k) for k in k_curve),
                levels=" ".join(levels))


FIELDS = ("config", "method", "K_nominal", "seed_set", "seed", "episodes", "final_K", "final_mean_length",
          "episodes_to_475", "train_steps", "wall_s", "anneal_done_episode", "curve", "K_curve", "levels")


def seed_set_of(seed: int) -> str:
    for name, seeds in SEED_SETS.items():
        if seed in seeds:
            return name
    raise ValueError(f"seed {seed} is in no seed set {SEED_SETS}")


def load_rows(path: Path) -> dict:
    """Rows of an earlier CSV keyed by (config, seed), with numeric fields converted. Every
    row must carry the seed set its seed belongs to (older CSVs without it are refused)."""
    if not path.is_file():
        return {}
    out = {}
    with path.open() as fh:
        for r in csv.DictReader(fh):
            if "seed_set" not in r:
                raise SystemExit(f"{path}: no seed_set column (a CSV of the first study); use a fresh --out-dir")
            r["K_nominal"], r["seed"], r["final_K"] = int(r["K_nominal"]), int(r["seed"]), int(r["final_K"])
            if r["seed_set"] != seed_set_of(r["seed"]):
                raise SystemExit(f"{path}: seed {r['seed']} labelled {r['seed_set']!r}")
            r["final_mean_length"], r["wall_s"] = float(r["final_mean_length"]), float(r["wall_s"])
            r["train_steps"], r["episodes"] = int(r["train_steps"]), int(r["episodes"])
            for key in ("episodes_to_475", "anneal_done_episode"):
                r[key] = int(r[key]) if r[key] else ""
            out[(r["config"], r["seed"])] = r
    return out


def machine() -> str:
    """The machine line of the result files (`camp_mujoco.experiments.provenance`; also used by oda_peer_check.py)."""
    return machine_line()


def ci95(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return float(v.mean()), float("nan")
    half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size)
    return float(v.mean()), float(half)


def summarise(rows: list[dict], cfgs: list[dict], seed_set: str) -> list[dict]:
    """Per configuration, over the rows of ``seed_set`` only."""
    out = []
    for cfg in cfgs:
        rs = [r for r in rows if r["config"] == cfg["name"] and r["seed_set"] == seed_set]
        if not rs:
            continue
        mean, half = ci95([r["final_mean_length"] for r in rs])
        kmean, khalf = ci95([r["final_K"] for r in rs])
        reached = [r["episodes_to_475"] for r in rs if r["episodes_to_475"] != ""]
        out.append(dict(config=cfg["name"], method=cfg["method"], label=cfg["label"], chosen_on=cfg["chosen_on"],
                        K_mean=kmean, K_ci=khalf, K_max=max(r["final_K"] for r in rs),
                        length_mean=mean, length_ci=half, seeds=len(rs),
                        seed_list=sorted(r["seed"] for r in rs),
                        seeds_ge_475=sum(r["final_mean_length"] >= SOLVED for r in rs),
                        seeds_target=sum(r["final_mean_length"] >= SOLVED and r["final_K"] <= TARGET_K for r in rs),
                        reached_475=len(reached),
                        episodes_to_475_median=float(np.median(reached)) if reached else float("nan"),
                        wall_mean=float(np.mean([r["wall_s"] for r in rs]))))
    return out


def parse_levels(text: str) -> list[tuple[int, int, float, int]]:
    """The ``levels`` column: (episode, quantizer samples, T, K) at each annealing level end."""
    out = []
    for entry in text.split():
        ep, n, temp, k = entry.split(":")
        out.append((int(ep), int(n), float(temp), int(k)))
    return out


def collapses(levels, min_drop: int = 10) -> list[tuple[int, int, float, int, int]]:
    """Levels that ended with at least ``min_drop`` fewer codevectors than the level before
    (a level starts with up to 2K after duplication, and merging back the pairs that did not
    separate only returns it to K; ending lower means prunes or further merges):
    (episode, the level's quantizer samples, T, K before, K after)."""
    out = []
    for (_, n0, _, k0), (ep, n1, temp, k1) in zip(levels, levels[1:]):
        if k0 - k1 >= min_drop:
            out.append((ep, n1 - n0, temp, k0, k1))
    return out


def anneal_lines(rows: list[dict], cfgs: list[dict], seed_set: str) -> list[str]:
    """Per ODA-type run of ``seed_set``: peak and final K of annealing and its collapses."""
    lines = ["| config | seed | annealing ended (episode) | peak K (at level ends) | final K | levels that lost >= 10 "
             "codevectors (episode, samples in the level, T, K before -> after) |", "|---|---|---|---|---|---|"]
    names = [c["name"] for c in cfgs if c["method"] in ("oda", "voda")]
    for r in sorted(rows, key=lambda r: (names.index(r["config"]) if r["config"] in names else -1, r["seed"])):
        if r["config"] not in names or r["seed_set"] != seed_set or not r["levels"]:
            continue
        lv = parse_levels(r["levels"])
        cs = "; ".join(f"{ep}, {n}, {t:.2g}, {a} -> {b}" for ep, n, t, a, b in collapses(lv)) or "-"
        lines.append(f"| {r['config']} | {r['seed']} | {r['anneal_done_episode'] or '-'} | "
                     f"{max(k for *_, k in lv)} | {r['final_K']} | {cs} |")
    return lines


def seed_range(seeds: list[int]) -> str:
    if seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
    return ",".join(map(str, seeds))


def table(summary: list[dict]) -> list[str]:
    lines = ["| config | method | chosen on | seeds | K (final, mean ± 95% CI) | greedy mean length ± 95% CI | "
             "seeds >= 475 | seeds >= 475 with K <= 100 | seeds reaching 475 | median episodes to 475 | wall s / run |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        ep = "-" if np.isnan(s["episodes_to_475_median"]) else f"{s['episodes_to_475_median']:.0f}"
        kci = "" if np.isnan(s["K_ci"]) else f" ± {s['K_ci']:.1f}"
        lci = "" if np.isnan(s["length_ci"]) else f" ± {s['length_ci']:.1f}"
        lines.append(f"| {s['config']} | {s['method']} | {s['chosen_on']} | {seed_range(s['seed_list'])} | "
                     f"{s['K_mean']:.1f}{kci} | {s['length_mean']:.1f}{lci} | {s['seeds_ge_475']}/{s['seeds']} | "
                     f"{s['seeds_target']}/{s['seeds']} | {s['reached_475']}/{s['seeds']} | {ep} | {s['wall_mean']:.1f} |")
    return lines


def write_results(out_dir: Path, rows, cfgs, args_line: str, elapsed: float, args) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    order = {c["name"]: i for i, c in enumerate(configs())}
    rows = sorted(rows, key=lambda r: (r["seed_set"] != "reported", order.get(r["config"], 1 << 30), r["seed"]))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS)
    w.writeheader()
    w.writerows(rows)
    atomic_write_bytes(out_dir / "cartpole_vq.csv", buf.getvalue().encode())

    rep = summarise(rows, cfgs, "reported")
    tun = summarise(rows, cfgs, "tuning")
    budgets = sorted({r["episodes"] for r in rows})

    def reproduce(seed_set):
        names = [c["name"] for c in configs() if any(r["config"] == c["name"] and r["seed_set"] == seed_set for r in rows)]
        n = len({r["seed"] for r in rows if r["seed_set"] == seed_set})
        every = [c["name"] for c in configs() if c["stage"] == "table"] if seed_set == "reported" else []
        sel = "" if names == every else f" --configs {','.join(names)}"
        return (f"`python benchmarks/cartpole_vq.py --episodes {'/'.join(map(str, budgets))} --seed-set {seed_set} "
                f"--seeds {n}{sel} --resume`")

    lines = [
        "# CartPole-v1: hybrid Q-learning with grid, SVQ, SOM, ODA and value-aware ODA state aggregation", "",
        "Commands that reproduce these rows into an empty `--out-dir` (runs are deterministic; "
        "`--workers 2` runs two at a time): "
        + " and ".join(reproduce(s) for s in ("reported", "tuning") if any(r["seed_set"] == s for r in rows))
        + f". Last invocation: `{args_line}`.", "",
        f"Machine: {machine()}; "
        + ("rows assembled from earlier invocations (--report-only)" if args.report_only
           else f"{args.workers} worker process(es)")
        + f"; sum of the per-run wall times {sum(r['wall_s'] for r in rows) / 60:.1f} min "
        f"(this invocation {elapsed / 60:.1f} min)."
        + (f" Load: {args.note}" if args.note else ""), "",
        f"Budget: {'/'.join(map(str, budgets))} training episodes per run; greedy evaluation every {args.eval_every} episodes on "
        f"{args.eval_episodes} fixed-seed episodes, final evaluation on {args.final_episodes}.", "",
        f"Seeds: the table reports seeds {seed_range(list(SEED_SETS['reported']))} ('reported'), which chose "
        "nothing. Configurations were chosen on the tuning seeds "
        f"{seed_range(list(SEED_SETS['tuning']))} or earlier (column 'chosen on'; 'first study (seeds 0-9)' is the "
        "committed study this one replaces). The CSV holds both sets (column seed_set).", "",
        f"Setup: observation (x_dot, theta, theta_dot) / {SCALE} for every method (thesis §4.1.2 drops "
        f"the cart position); Q-learning {BASE}. Quantizer and agent parameters of each configuration "
        "are in `configs()` of the script.", "",
        "## Reported seeds", "",
    ]
    if rep:
        lines += table(rep)
        ok = [s for s in rep if s["seeds"] >= 10 and s["seeds_target"] >= TARGET_SEEDS * s["seeds"]]
        vq = [s["config"] for s in ok if s["method"] in ("oda", "voda")]
        lines += ["", f"Target (greedy mean >= {SOLVED:.0f} with <= {TARGET_K} codevectors on >= 7 of 10 reported "
                  "seeds): " + ("met by " + ", ".join(s["config"] for s in ok) if ok else "NOT met by any configuration")
                  + "; by a Q-ODA configuration (the issue's target): " + (", ".join(vq) if vq else "NOT met") + "."]
    else:
        lines += ["(no reported runs yet)"]
    if rep and any(r["levels"] for r in rows if r["seed_set"] == "reported"):
        lines += ["", "## Annealing logs of the ODA-type runs (reported seeds)", "",
                  "From the CSV's `levels` column (episode:samples:T:K at every level end). Listed: levels that "
                  "ended with >= 10 fewer codevectors than the level before (prunes and merges beyond the pairs "
                  "that did not separate; see cartpole_vq_discussion.md).", ""]
        lines += anneal_lines(rows, cfgs, "reported")
    if tun:
        lines += ["", "## Tuning seeds (used to choose configurations; not evidence)", ""] + table(tun)
    lines += [""]
    atomic_write_bytes(out_dir / "cartpole_vq.md", ("\n".join(lines) + "\n").encode())
    if rep:
        plot(out_dir / "cartpole_vq.png", rep, args)


def plot(path: Path, summary: list[dict], args) -> None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # plotting is optional (bench extra)
        return
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    markers = {"grid": "s", "svq": "^", "som": "o", "oda": "D", "voda": "*"}
    for label in dict.fromkeys(s["label"] for s in summary):
        ss = [s for s in summary if s["label"] == label]
        ax.errorbar([s["K_mean"] for s in ss], [s["length_mean"] for s in ss],
                    yerr=[0 if np.isnan(s["length_ci"]) else s["length_ci"] for s in ss],
                    marker=markers.get(ss[0]["method"], "x"), capsize=3, label=label)
    ax.axhline(SOLVED, color="grey", ls="--", lw=0.8)
    ax.set_xscale("log")
    ticks = [t for t in (16, 32, 64, 100, 200, 500, 1000) if min(s["K_mean"] for s in summary) / 1.5 <= t
             <= max(s["K_mean"] for s in summary) * 1.5]
    ax.set_xticks(ticks)
    ax.set_xticklabels([str(t) for t in ticks], fontsize=8)
    ax.minorticks_off()
    ax.set_xlabel("number of codevectors K")
    ax.set_ylabel("greedy mean episode length (of 500)")
    n = max(s["seeds"] for s in summary)
    ax.set_title(f"CartPole-v1, {args.episodes} episodes, {n} reported seeds (95% CI)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _job(job):
    return run_one(*job)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--seed-set", choices=sorted(SEED_SETS), default="reported",
                   help="tuning: choose configurations on these; reported: the table's seeds (choose nothing on them)")
    p.add_argument("--seeds", type=int, default=None,
                   help="the first N seeds of the set (default: 5 tuning, 10 reported)")
    p.add_argument("--eval-every", type=int, default=50)
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--final-episodes", type=int, default=20)
    p.add_argument("--configs", default="", help="comma-separated config names (default: all)")
    p.add_argument("--workers", type=int, default=1, help="parallel runs (processes)")
    p.add_argument("--out-dir", type=Path, default=Path(__file__).resolve().parent / "results")
    p.add_argument("--resume", action="store_true",
                   help="keep the rows already in out-dir/cartpole_vq.csv and reuse those of the requested runs "
                        "(runs are deterministic); without it an existing CSV is an error")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: rewrite the Markdown, CSV and figure from the rows kept (--resume / --merge)")
    p.add_argument("--note", default="", help="a load note for the Markdown (what else ran on the machine)")
    p.add_argument("--merge", type=Path, action="append", default=[],
                   help="also keep the rows of this CSV (e.g. of a parallel invocation); repeatable")
    args = p.parse_args(argv)
    all_seeds = SEED_SETS[args.seed_set]
    n = DEFAULT_SEEDS[args.seed_set] if args.seeds is None else args.seeds
    if not 1 <= n <= len(all_seeds):
        p.error(f"--seeds must be in 1..{len(all_seeds)} for the {args.seed_set} set")
    seeds = all_seeds[:n]
    cfgs = configs()
    if args.configs:
        wanted = set(args.configs.split(","))
        unknown = wanted - {c["name"] for c in cfgs}
        if unknown:
            p.error(f"unknown configs {sorted(unknown)}; known: {[c['name'] for c in cfgs]}")
        cfgs = [c for c in cfgs if c["name"] in wanted]
    if args.seed_set == "reported":
        untuned = [c["name"] for c in cfgs if c["stage"] != "table"]
        if untuned and args.configs:
            p.error(f"{untuned} are tuning candidates (stage 'tuning' in configs()): run them on --seed-set tuning")
        cfgs = [c for c in cfgs if c["stage"] == "table"]
    csv_path = args.out_dir / "cartpole_vq.csv"
    if csv_path.is_file() and not args.resume:
        p.error(f"{csv_path} exists: pass --resume to keep and reuse its rows, or use a fresh --out-dir")
    args_line = "python benchmarks/cartpole_vq.py " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    t0 = time.perf_counter()
    done = load_rows(csv_path) if args.resume else {}
    for extra in args.merge:
        done.update(load_rows(extra))
    known = {c["name"] for c in configs()}
    stale = sorted({k[0] for k in done} - known)
    if stale:
        p.error(f"the CSV holds rows of configurations no longer in configs(): {stale}")
    jobs = [(cfg, seed, args.seed_set, args.episodes, args.eval_every, args.eval_episodes, args.final_episodes)
            for cfg in cfgs for seed in seeds
            if (cfg["name"], seed) not in done or done[(cfg["name"], seed)]["episodes"] != args.episodes]
    if args.report_only:
        jobs = []
    rows = dict(done)

    def finished(r):
        rows[(r["config"], r["seed"])] = r
        print(f"{r['config']:>16} seed {r['seed']}: final {r['final_mean_length']:6.1f}  K {r['final_K']:4d}  "
              f"to475 {r['episodes_to_475'] or '-':>5}  {r['wall_s']:6.1f}s", flush=True)
        write_results(args.out_dir, list(rows.values()), configs(), args_line.strip(), time.perf_counter() - t0, args)

    if args.workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            for r in pool.map(_job, jobs):
                finished(r)
    else:
        for job in jobs:
            finished(_job(job))
    if not jobs:
        write_results(args.out_dir, list(rows.values()), configs(), args_line.strip(), time.perf_counter() - t0, args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
