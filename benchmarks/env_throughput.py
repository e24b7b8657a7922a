"""Random-policy throughput of the registered CAMP environments, in decisions per second.

    python benchmarks/env_throughput.py [--decisions N] [--repeats R] [--scenario NAME]
                                        [--num-envs N] [--no-mujoco] [--out FILE.md]

The native vector env (``gym.make_vec("camp_mujoco/CampNav-v0", num_envs=N,
vectorization_mode="vector_entry_point")``, default N = 256) is timed in the same run,
alternating with ``CampNav-v0``, one process, one thread (``OMP_NUM_THREADS=1`` etc. are
set before numpy is imported), with uniformly random actions and its own autoreset; its
decisions/s count every robot's decision (N per step).

Each env is made with ``gym.make`` (so the registry's wrappers are included), reset with a
fixed seed and stepped with uniformly random actions (seeded), resetting at episode end.
The raw backend alone (``backend.step_decision`` with the same random headings, no radio,
reward or wrappers) is timed in the same run as the baseline the env overhead is relative to.
The kinematic backend's decision table is filled before timing (``warm_up``).

The kinematic env and its backend are timed ``--repeats`` times, alternating, and reported
as the median with the range (the development machine is shared: one run can be slowed by
other work); MuJoCo (50 ms a decision) once. The 1-minute load average before and after the
run goes into the result file.
"""

from __future__ import annotations

import argparse
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: no BLAS threads in the batched products
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym  # noqa: E402

import camp_mujoco  # noqa: E402,F401  (registers the envs)
from camp_mujoco.envs.camp_nav import HEADINGS_RAD  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402

from camp_mujoco.experiments.provenance import machine_line  # noqa: E402


def warm_up(env) -> None:
    """Fill the kinematic backend's lazily built decision table (a one-off ~2.5 s per
    process) and the task model's copy of it, so the timing measures steady state; MuJoCo
    has nothing to warm."""
    backend = env.unwrapped.backend
    if hasattr(backend, "warm_up"):
        backend.warm_up(env.unwrapped.step_length)
        env.unwrapped.model.table.warm_up()


def time_env(env_id: str, scenario: str, decisions: int, seed: int = 0) -> float:
    env = gym.make(env_id, scenario=scenario)
    warm_up(env)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for _ in range(10):  # warm-up
        env.step(int(rng.integers(8)))
    env.reset(seed=seed)
    start = time.perf_counter()
    for _ in range(decisions):
        _, _, terminated, truncated, _ = env.step(int(rng.integers(8)))
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return decisions / elapsed


def time_backend(env_id: str, scenario: str, decisions: int, seed: int = 0) -> float:
    env = gym.make(env_id, scenario=scenario).unwrapped
    warm_up(env)
    env.reset(seed=seed)
    backend = env.backend
    start_pose = backend.pose
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    for _ in range(decisions):
        result = backend.step_decision(float(HEADINGS_RAD[rng.integers(8)]), env.step_length)
        if result.collided:
            backend.reset(*start_pose)
    elapsed = time.perf_counter() - start
    env.close()
    return decisions / elapsed


def time_vector(env_id: str, scenario: str, num_envs: int, decisions: int,
                seed: int = 0) -> float:
    """Decisions/s of the native vector env over at least ``decisions`` robot decisions."""
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        scenario=scenario)
    rng = np.random.default_rng(seed)
    envs.model.table.warm_up()
    envs.reset(seed=seed)
    for _ in range(10):  # warm-up
        envs.step(rng.integers(8, size=num_envs))
    steps = max(1, -(-decisions // num_envs))
    start = time.perf_counter()
    for _ in range(steps):
        envs.step(rng.integers(8, size=num_envs))
    elapsed = time.perf_counter() - start
    envs.close()
    return steps * num_envs / elapsed


def _rate(values: list[float]) -> str:
    """Median of decisions/s, with the range when there are several runs."""
    median = statistics.median(values)
    if len(values) == 1:
        return f"{median:.0f}"
    return f"{median:.0f} ({min(values):.0f}-{max(values):.0f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=5000,
                        help="decisions timed per kinematic env (MuJoCo: a tenth)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="timed runs of the kinematic env and backend (median reported)")
    parser.add_argument("--scenario", default="thesis")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" /
                                             "env_throughput.md"))
    parser.add_argument("--num-envs", type=int, default=256,
                        help="robots of the native vector env (its decisions/s count all)")
    parser.add_argument("--no-mujoco", action="store_true", help="skip CampNavMujoco-v0")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    rows = []
    kinematic = "camp_mujoco/CampNav-v0"
    repeats = max(1, args.repeats)
    raws, fulls, vectors = [], [], []
    for _ in range(repeats):  # alternating, so a slow phase of the machine hits all three
        raws.append(time_backend(kinematic, args.scenario, args.decisions))
        fulls.append(time_env(kinematic, args.scenario, args.decisions))
        vectors.append(time_vector(kinematic, args.scenario, args.num_envs,
                                   20 * args.decisions))
    ratio = statistics.median(fulls) / statistics.median(raws)
    rows.append((kinematic, args.decisions, repeats, fulls, raws, ratio))
    speedup = statistics.median(vectors) / statistics.median(fulls)
    per_run = [v / f for v, f in zip(vectors, fulls)]
    print(f"{kinematic:30s} env {_rate(fulls):>20s} decisions/s   backend alone "
          f"{_rate(raws):>20s} decisions/s   env/backend {ratio:.2f}")
    print(f"vector env N={args.num_envs:<5d}           {_rate(vectors):>20s} decisions/s   "
          f"/ CampNav-v0 {speedup:.1f}x (per run {min(per_run):.1f}-{max(per_run):.1f}x)")
    if not args.no_mujoco:
        env_id, n = "camp_mujoco/CampNavMujoco-v0", max(50, args.decisions // 10)
        raw, full = [time_backend(env_id, args.scenario, n)], [time_env(env_id, args.scenario, n)]
        rows.append((env_id, n, 1, full, raw, full[0] / raw[0]))
        print(f"{env_id:30s} env {_rate(full):>20s} decisions/s")
    load_after = os.getloadavg()[0]
    command = "python benchmarks/env_throughput.py " + " ".join(sys.argv[1:])
    lines = [
        "# Random-policy throughput of the CAMP environments",
        "",
        f"Command: `{command.strip()}`",
        "",
        f"Machine: {machine_line()}; one process, one thread; 1-minute load average "
        f"{load_before:.2f} before and {load_after:.2f} after the run.",
        f"Scenario `{args.scenario}`, uniformly random actions (seed 0), reset at episode end.",
        "Decisions/s: median of the runs (range in brackets); env / backend: ratio of the "
        "medians. The kinematic env, its backend and the vector env were timed alternately "
        "in the same run.",
        "",
        "| env id | decisions timed | runs | env decisions/s | backend alone decisions/s "
        "| env / backend |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| `{e}` | {n} | {k} | {_rate(f)} | {_rate(r)} | {q:.2f} |"
              for e, n, k, f, r, q in rows]
    lines += [
        "",
        "## Native vector env",
        "",
        f"`gym.make_vec(\"{kinematic}\", num_envs={args.num_envs}, "
        "vectorization_mode=\"vector_entry_point\")`, uniformly random actions, its own "
        f"NEXT_STEP autoreset; at least {20 * args.decisions} robot decisions per run.",
        "",
        "| N | runs | decisions/s (all robots) | / `CampNav-v0` (ratio of medians) "
        "| per-run ratio |",
        "|---|---|---|---|---|",
        f"| {args.num_envs} | {repeats} | {_rate(vectors)} | {speedup:.1f}x "
        f"| {min(per_run):.1f}-{max(per_run):.1f}x |",
    ]
    atomic_write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
