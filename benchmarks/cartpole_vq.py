"""CartPole study of hybrid Q-learning with grid, SVQ, SOM and ODA state aggregation.

Reproduces the shape of the thesis's Fig. 5.9 (greedy episode length vs number of
codevectors) on gymnasium CartPole-v1 (500-step episodes). For every configuration and seed:
train for ``--episodes`` episodes, evaluate the greedy policy every ``--eval-every`` episodes
on ``--eval-episodes`` fixed-seed episodes, and finally on ``--final-episodes`` episodes.

Metrics per run: final greedy mean episode length, episodes until the periodic greedy
evaluation first reaches a mean >= 475 (missing if never), final K, wall time. The summary
gives per configuration the mean over seeds with a 95% t-interval, and how many seeds reach
>= 475. Results (Markdown, CSV, PNG) are written atomically to ``--out-dir``.

    python benchmarks/cartpole_vq.py                       # the full study (~30 min, 1 core)
    python benchmarks/cartpole_vq.py --episodes 20 --seeds 2 --out-dir /tmp/cp   # smoke run

Seeding: run (config, seed) uses agent seed ``seed`` and training episode e resets the
environment with seed ``10_000 * seed + e``; evaluation episode i uses ``10**7 + i`` for all.
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import platform
import shlex
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from camp_mujoco.agents import HybridQAgent, make_quantizer  # noqa: E402
from camp_mujoco.io.atomic import atomic_write_bytes  # noqa: E402

SOLVED = 475.0
# Q-learning settings: thesis §3.6 defaults (gamma 0.99, alpha 0.5, epsilon 1 -> 0.01) with
# faster decays (epsilon 0.99 and alpha 0.995 per episode instead of 0.995 and 0.999) so that
# learning settles within our reduced budget of 1000 episodes; alpha is floored at 0.01.
BASE = dict(gamma=0.99, alpha=0.5, alpha_decay=0.995, alpha_min=0.01, epsilon=1.0,
            epsilon_decay=0.99, epsilon_min=0.01)
# Observation used by every method (thesis §4.1.2): (x_dot, theta, theta_dot) without the cart
# position, each divided by a fixed scale [m/s, rad, rad/s] so the box is about [-1, 1]^3.
SCALE = [3.0, 0.21, 3.5]


def configs() -> list[dict]:
    """The configurations of the study: name, method, nominal K, quantizer and agent params."""
    out = []
    for bins in ([2, 6, 8], [4, 12, 12]):
        out.append(dict(method="grid", K=int(np.prod(bins)),
                        quantizer=dict(low=-1.0, high=1.0, bins=bins),
                        agent=dict(BASE, vq_every=0)))
    for bins in ([2, 2, 4], [2, 6, 8]):
        # SVQ initialised on the grid, winner update at every step, beta decaying faster than alpha
        out.append(dict(method="svq", K=int(np.prod(bins)),
                        quantizer=dict(dim=3, init="grid", low=-1.0, high=1.0, bins=bins),
                        agent=dict(BASE, vq_every=1, vq_step=0.05, vq_step_decay=0.99)))
    for lat in ([4, 4], [8, 8]):
        # thesis §5.1.1: replay of 32 states per codevector update, an update every 10 steps
        out.append(dict(method="som", K=int(np.prod(lat)),
                        quantizer=dict(dim=3, lattice=lat, init="uniform", low=-1.0, high=1.0,
                                       sigma0=max(lat) / 2.0, sigma_decay=0.9999, sigma_min=0.0),
                        agent=dict(BASE, vq_every=10, vq_step=0.1, vq_step_decay=0.99,
                                   replay_capacity=10_000, replay_batch=0, vq_replay_batch=32)))
    # ODA: thesis §5.1.1 found an update every other step best; after the first study we
    # added an update at every step (tried on 6 seeds of the first study, so not independent)
    for every, kmaxes in ((2, (16, 64)), (1, (16, 64, 100))):
        for kmax in kmaxes:
            out.append(dict(method="oda", K=kmax, variant="" if every == 2 else "every1",
                            quantizer=dict(dim=3, K_max=kmax, T_max=9.0, T_min=1e-3, gamma=0.8,
                                           divergence="euclidean", update_mode="batch"),
                            agent=dict(BASE, vq_every=every)))
    for c in out:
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
        obs, _ = env.reset(seed=10**7 + i)
        steps = 0
        while True:
            obs, _, term, trunc, _ = env.step(agent.greedy_action(obs))
            steps += 1
            if term or trunc:
                break
        lengths.append(steps)
    return float(np.mean(lengths))


def run_one(cfg: dict, seed: int, episodes: int, eval_every: int, eval_episodes: int, final_episodes: int) -> dict:
    env = make_env()
    eval_env = make_env()
    quantizer = make_quantizer(cfg["method"], **cfg["quantizer"])
    agent = HybridQAgent(env.observation_space, env.action_space, quantizer, seed=seed, **cfg["agent"])
    t0 = time.perf_counter()
    reached = None
    steps = 0
    curve = []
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
        if (ep + 1) % eval_every == 0:
            score = evaluate(agent, eval_env, eval_episodes)
            curve.append(score)
            if reached is None and score >= SOLVED:
                reached = ep + 1
    final = evaluate(agent, eval_env, final_episodes)
    return dict(config=cfg["name"], method=cfg["method"], K_nominal=cfg["K"], seed=seed,
                final_K=agent.quantizer.K, final_mean_length=final,
                episodes_to_475="" if reached is None else reached,
                train_steps=steps, wall_s=round(time.perf_counter() - t0, 2),
                curve=" ".join(f"{c:.0f}" for c in curve))


def load_rows(path: Path) -> dict:
    """Rows of an earlier CSV keyed by (config, seed), with numeric fields converted."""
    if not path.is_file():
        return {}
    out = {}
    with path.open() as fh:
        for r in csv.DictReader(fh):
            r["K_nominal"], r["seed"], r["final_K"] = int(r["K_nominal"]), int(r["seed"]), int(r["final_K"])
            r["final_mean_length"], r["wall_s"] = float(r["final_mean_length"]), float(r["wall_s"])
            r["train_steps"] = int(r["train_steps"])
            r["episodes_to_475"] = int(r["episodes_to_475"]) if r["episodes_to_475"] else ""
            out[(r["config"], r["seed"])] = r
    return out


def ci95(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return float(v.mean()), float("nan")
    half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size)
    return float(v.mean()), float(half)


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, Python {platform.python_version()}, numpy {np.__version__}, gymnasium {gym.__version__}"


def summarise(rows: list[dict], cfgs: list[dict]) -> list[dict]:
    out = []
    for cfg in cfgs:
        rs = [r for r in rows if r["config"] == cfg["name"]]
        if not rs:
            continue
        mean, half = ci95([r["final_mean_length"] for r in rs])
        kmean, khalf = ci95([r["final_K"] for r in rs])
        reached = [r["episodes_to_475"] for r in rs if r["episodes_to_475"] != ""]
        out.append(dict(config=cfg["name"], method=cfg["method"], label=cfg["label"], K_mean=kmean, K_ci=khalf,
                        K_max=max(r["final_K"] for r in rs), length_mean=mean, length_ci=half,
                        seeds=len(rs), seeds_ge_475=sum(r["final_mean_length"] >= SOLVED for r in rs),
                        reached_475=len(reached),
                        episodes_to_475_median=float(np.median(reached)) if reached else float("nan"),
                        wall_mean=float(np.mean([r["wall_s"] for r in rs]))))
    return out


def write_results(out_dir: Path, rows, summary, args_line: str, elapsed: float, args) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    fields = list(rows[0].keys())
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields)
    w.writeheader()
    w.writerows(rows)
    atomic_write_bytes(out_dir / "cartpole_vq.csv", buf.getvalue().encode())

    lines = [
        "# CartPole-v1: hybrid Q-learning with grid, SVQ, SOM and ODA state aggregation", "",
        f"Command: `{args_line}`", "",
        f"Machine: {machine()}; 1 worker process; sum of the per-run wall times "
        f"{sum(r['wall_s'] for r in rows) / 60:.1f} min (this invocation {elapsed / 60:.1f} min).", "",
        f"Budget: {args.episodes} training episodes per run, {args.seeds} seeds per configuration "
        f"(seeds 0..{args.seeds - 1}); greedy evaluation every {args.eval_every} episodes on "
        f"{args.eval_episodes} fixed-seed episodes, final evaluation on {args.final_episodes}."
        + (" Scaled down from the thesis's 2000 episodes." if args.episodes < 2000 else ""), "",
        f"Setup: observation (x_dot, theta, theta_dot) / {SCALE} for every method (thesis §4.1.2 drops "
        f"the cart position); Q-learning {BASE}. Quantizer and agent parameters of each configuration "
        "are in `configs()` of the script.", "",
        "| config | method | K (final, mean ± 95% CI) | greedy mean length ± 95% CI | seeds >= 475 | "
        "seeds reaching 475 | median episodes to 475 | wall s / run |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        ep = "-" if np.isnan(s["episodes_to_475_median"]) else f"{s['episodes_to_475_median']:.0f}"
        kci = "" if np.isnan(s["K_ci"]) else f" ± {s['K_ci']:.1f}"
        lci = "" if np.isnan(s["length_ci"]) else f" ± {s['length_ci']:.1f}"
        lines.append(f"| {s['config']} | {s['method']} | {s['K_mean']:.1f}{kci} | {s['length_mean']:.1f}{lci} | "
                     f"{s['seeds_ge_475']}/{s['seeds']} | {s['reached_475']}/{s['seeds']} | {ep} | {s['wall_mean']:.1f} |")
    ok = [s for s in summary if s["K_max"] <= 100 and s["seeds_ge_475"] >= 0.7 * s["seeds"]]
    lines += ["", "Target (mean >= 475 with <= 100 codevectors in >= 7 of 10 seeds): "
              + ("met by " + ", ".join(s["config"] for s in ok) if ok else "NOT met by any configuration"), ""]
    atomic_write_bytes(out_dir / "cartpole_vq.md", ("\n".join(lines) + "\n").encode())

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # plotting is optional (bench extra)
        return
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    markers = {"grid": "s", "svq": "^", "som": "o", "oda": "D"}
    for label in dict.fromkeys(s["label"] for s in summary):
        ss = [s for s in summary if s["label"] == label]
        ax.errorbar([s["K_mean"] for s in ss], [s["length_mean"] for s in ss],
                    yerr=[0 if np.isnan(s["length_ci"]) else s["length_ci"] for s in ss],
                    marker=markers[ss[0]["method"]], capsize=3, label=label)
    ax.axhline(SOLVED, color="grey", ls="--", lw=0.8)
    ax.set_xscale("log")
    ticks = [t for t in (16, 32, 64, 100, 200, 500, 1000) if min(s["K_mean"] for s in summary) / 1.5 <= t
             <= max(s["K_mean"] for s in summary) * 1.5]
    ax.set_xticks(ticks)
    ax.set_xticklabels([str(t) for t in ticks], fontsize=8)
    ax.minorticks_off()
    ax.set_xlabel("number of codevectors K")
    ax.set_ylabel("greedy mean episode length (of 500)")
    ax.set_title(f"CartPole-v1, {args.episodes} episodes, {args.seeds} seeds (95% CI)")
    ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(out_dir / "cartpole_vq.png", buf.getvalue())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=700)
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--eval-every", type=int, default=50)
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--final-episodes", type=int, default=20)
    p.add_argument("--configs", default="", help="comma-separated config names (default: all)")
    p.add_argument("--out-dir", type=Path, default=Path(__file__).resolve().parent / "results")
    p.add_argument("--resume", action="store_true",
                   help="reuse the (config, seed) rows already in out-dir/cartpole_vq.csv (runs are deterministic)")
    args = p.parse_args(argv)
    cfgs = configs()
    if args.configs:
        wanted = set(args.configs.split(","))
        unknown = wanted - {c["name"] for c in cfgs}
        if unknown:
            p.error(f"unknown configs {sorted(unknown)}; known: {[c['name'] for c in cfgs]}")
        cfgs = [c for c in cfgs if c["name"] in wanted]
    args_line = "python benchmarks/cartpole_vq.py " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    t0 = time.perf_counter()
    done = load_rows(args.out_dir / "cartpole_vq.csv") if args.resume else {}
    rows = []
    for cfg in cfgs:
        for seed in range(args.seeds):
            if (cfg["name"], seed) in done:
                rows.append(done[(cfg["name"], seed)])
                continue
            r = run_one(cfg, seed, args.episodes, args.eval_every, args.eval_episodes, args.final_episodes)
            rows.append(r)
            print(f"{r['config']:>10} seed {seed}: final {r['final_mean_length']:6.1f}  K {r['final_K']:4d}  "
                  f"to475 {r['episodes_to_475'] or '-':>5}  {r['wall_s']:6.1f}s", flush=True)
        write_results(args.out_dir, rows, summarise(rows, cfgs), args_line.strip(), time.perf_counter() - t0, args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
