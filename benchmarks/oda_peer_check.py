"""Peer check of our ODA quantizer against the reference implementation.

Reference: PyPI ``online-deterministic-annealing`` (C. Mavridis, MIT; a benchmark-only
dependency in the ``bench`` extra). On the same data (5 Gaussian islands in 2-D, and
recorded CartPole-v1 states in 4-D, standardised) and the same sample stream we compare,
for K_max = 16, 64, 128, 256:

* the number of codevectors at the end and the distortion ``mean_n min_k ||x_n - mu_k||^2``
  after one annealing run over at most ``--samples`` samples (both stop earlier when their
  own termination test fires);
* the per-sample update time at a fixed K (K codevectors in place, no splitting): our batch
  and sequential forms against the reference's ``sa_step`` (its SA update alone, without its
  Python convergence test, so the reference time is a lower bound). Each time is the best of
  ``--repeats`` means over a block of samples, measured in this same run; the ratio is
  printed.

Temperatures: the reference uses lambda in (0, 1) with T = lambda / (1 - lambda); we pass
the same annealing in each convention (T_max 9 <-> lambda 0.9; gamma 0.8 in both).

    python benchmarks/oda_peer_check.py
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shlex
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from camp_mujoco.agents import ODAQuantizer  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cartpole_vq import machine  # noqa: E402

KS = (16, 64, 128, 256)


def islands(n_per=2000, seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    means = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0], [4.0, 4.0], [2.0, 2.0]])
    x = np.concatenate([m + 0.3 * rng.standard_normal((n_per, 2)) for m in means])
    return x[rng.permutation(len(x))]


def cartpole_states(n=10_000, seed=0) -> np.ndarray:
    """States visited by a seeded random policy on CartPole-v1, standardised per feature."""
    rng = np.random.default_rng(seed)
    env = gym.make("CartPole-v1")
    out = []
    ep = 0
    while len(out) < n:
        obs, _ = env.reset(seed=seed * 100_000 + ep)
        ep += 1
        while True:
            out.append(obs)
            obs, _, term, trunc, _ = env.step(int(rng.integers(2)))
            if term or trunc or len(out) >= n:
                break
    x = np.asarray(out, dtype=float)
    x = (x - x.mean(0)) / x.std(0)
    return x[rng.permutation(len(x))]


def distortion(x: np.ndarray, mu: np.ndarray) -> float:
    d = ((x[:, None, :] - mu[None, :, :]) ** 2).sum(-1)
    return float(d.min(axis=1).mean())


def ref_model(K, t_min_lambda):
    from online_deterministic_annealing.oda import ODA
    return ODA(Kmax=[K], Tmax=[0.9], Tmin=[t_min_lambda], gamma_schedule=[[0.8, 0.8]], gamma_steady=[0.8],
               verbose=0, jit=True)


def anneal_ours(x, K, t_min, samples, mode):
    q = ODAQuantizer(x.shape[1], K_max=K, T_max=9.0, T_min=t_min, gamma=0.8, update_mode=mode, seed=0)
    t0 = time.perf_counter()
    n = 0
    while not q.done and n < samples:
        q.update(x[n % len(x)])
        n += 1
    return q.K, distortion(x, q.mu), n, time.perf_counter() - t0


def anneal_ref(x, K, t_min, samples):
    lam = t_min / (1.0 + t_min)
    m = ref_model(K, lam)
    y0 = np.zeros(1)
    t0 = time.perf_counter()
    n = 0
    with contextlib.redirect_stdout(io.StringIO()):
        while not m.trained and n < samples:
            m.train_step([x[n % len(x)]], y0, 0)
            n += 1
    elapsed = time.perf_counter() - t0
    mu = np.asarray(m.myX[-1] if len(m.myX[-1]) else m.x, dtype=float)
    return len(mu), distortion(x, mu), n, elapsed


def per_sample_time_ours(x, K, mode, n, repeats, rng):
    best = np.inf
    for _ in range(repeats):
        q = ODAQuantizer(x.shape[1], K_max=K, T_max=1.0, T_min=1e-3, conv_count=10**9, update_mode=mode)
        q.mu = x[rng.choice(len(x), K, replace=False)].copy()
        q.rho = np.full(K, 1.0 / K)
        q.sigma = q.mu * q.rho[:, None]
        q.perturbed = q.initialized = True
        t0 = time.perf_counter()
        for i in range(n):
            q.update(x[i % len(x)])
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def per_sample_time_ref(x, K, n, repeats, rng):
    best = np.inf
    y0 = np.zeros(1, dtype=np.float32)
    for _ in range(repeats):
        m = ref_model(K + 1, 0.01)
        m.T = 0.5  # lambda 0.5 <-> T = 1, as for ours
        for mu in x[rng.choice(len(x), K, replace=False)]:
            m.insert_codevector(mu.astype(np.float32), y0, 0, px=1.0 / K)
        m.classes = [0]
        m.perturbed = True
        m.sa_step([x[0].astype(np.float32)], y0, 0)  # numba compile / warm-up
        t0 = time.perf_counter()
        for i in range(n):
            m.sa_step([x[i % len(x)].astype(np.float32)], y0, 0)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--samples", type=int, default=20_000, help="max samples per annealing run")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--ks", default=",".join(map(str, KS)))
    p.add_argument("--out-dir", type=Path, default=Path(__file__).resolve().parent / "results")
    args = p.parse_args(argv)
    ks = [int(k) for k in args.ks.split(",")]
    args_line = "python benchmarks/oda_peer_check.py " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    rng = np.random.default_rng(0)
    data = {"islands (2-D, 5 x 2000)": (islands(), 0.25), "CartPole states (4-D, 10000)": (cartpole_states(), 1e-3)}
    lines = ["# ODA peer check: ours vs the reference `online-deterministic-annealing`", "",
             f"Command: `{args_line.strip()}`", "", f"Machine: {machine()}; 1 process.", "",
             "## Annealing runs (same sample stream, stop at own termination or the sample cap)", "",
             "T_max = 9 (lambda 0.9), gamma = 0.8; T_min = 0.25 on the islands (above the islands' "
             "critical temperature, so the right answer is K = 5), T_min = 1e-3 on CartPole.", "",
             "| data | K_max | impl | final K | distortion | samples used | s per 1000 samples |",
             "|---|---|---|---|---|---|---|"]
    for dname, (x, t_min) in data.items():
        for K in ks:
            for impl in ("ours batch", "ours sequential", "reference"):
                if impl == "reference":
                    k, dist, n, el = anneal_ref(x, K, t_min, args.samples)
                else:
                    k, dist, n, el = anneal_ours(x, K, t_min, args.samples, impl.split()[1])
                lines.append(f"| {dname} | {K} | {impl} | {k} | {dist:.4f} | {n} | {1000 * el / max(n, 1):.2f} |")
                print(lines[-1], flush=True)
    lines += ["", "## Per-sample update time at fixed K (d = 4, CartPole states)", "",
              "| K | ours batch (us) | ours sequential (us) | reference sa_step (us) | reference / ours batch |",
              "|---|---|---|---|---|"]
    x = data["CartPole states (4-D, 10000)"][0]
    for K in ks:
        n_ref = max(20, int(4000 / K))
        tb = per_sample_time_ours(x, K, "batch", 2000, args.repeats, rng)
        ts = per_sample_time_ours(x, K, "sequential", max(20, int(8000 / K)), args.repeats, rng)
        tr = per_sample_time_ref(x, K, n_ref, args.repeats, rng)
        lines.append(f"| {K} | {tb * 1e6:.1f} | {ts * 1e6:.1f} | {tr * 1e6:.1f} | {tr / tb:.0f}x |")
        print(lines[-1], flush=True)
    lines += ["", "Ours batch is O(K d) numpy vector operations per sample; ours sequential is O(K d) "
              "arithmetic but a Python loop over k; the reference recomputes all K divergences for "
              "each of the K codevectors (O(K^2 d)) inside numba.", ""]
    args.out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out_dir / "oda_peer_check.md", "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
