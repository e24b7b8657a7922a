"""Random-policy throughput of the registered CAMP environments, in decisions per second.

    python benchmarks/env_throughput.py [--decisions N] [--scenario NAME] [--out FILE.md]

Each env is made with ``gym.make`` (so the registry's wrappers are included), reset with a
fixed seed and stepped with uniformly random actions (seeded), resetting at episode end.
The raw backend alone (``backend.step_decision`` with the same random headings, no radio,
reward or wrappers) is timed in the same run as the baseline the env overhead is relative to.
The kinematic backend's decision table is filled before timing (``warm_up``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym  # noqa: E402

import camp_mujoco  # noqa: E402,F401  (registers the envs)
from camp_mujoco.envs.camp_nav import HEADINGS_RAD  # noqa: E402
from camp_mujoco.io.atomic import atomic_write_text  # noqa: E402

from _machine import machine_line  # noqa: E402


def warm_up(env) -> None:
    """Fill the kinematic backend's lazily built decision table (a one-off ~2.5 s per
    process), so the timing measures steady state; MuJoCo has nothing to warm."""
    backend = env.unwrapped.backend
    if hasattr(backend, "warm_up"):
        backend.warm_up(env.unwrapped.step_length)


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=5000,
                        help="decisions timed per kinematic env (MuJoCo: a tenth)")
    parser.add_argument("--scenario", default="thesis")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" /
                                             "env_throughput.md"))
    args = parser.parse_args()
    rows = []
    for env_id, n in (("camp_mujoco/CampNav-v0", args.decisions),
                      ("camp_mujoco/CampNavMujoco-v0", max(50, args.decisions // 10))):
        raw = time_backend(env_id, args.scenario, n)
        full = time_env(env_id, args.scenario, n)
        rows.append((env_id, n, full, raw))
        print(f"{env_id:30s} env {full:9.0f} decisions/s   backend alone {raw:9.0f} "
              f"decisions/s   env/backend {full / raw:.2f}")
    command = "python benchmarks/env_throughput.py " + " ".join(sys.argv[1:])
    lines = [
        "# Random-policy throughput of the CAMP environments",
        "",
        f"Command: `{command.strip()}`",
        "",
        f"Machine: {machine_line()}; one process, one thread.",
        f"Scenario `{args.scenario}`, uniformly random actions (seed 0), reset at episode end.",
        "",
        "| env id | decisions timed | env decisions/s | backend alone decisions/s | env / backend |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| `{e}` | {n} | {f:.0f} | {r:.0f} | {f / r:.2f} |" for e, n, f, r in rows]
    atomic_write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
