"""Per-decision time of ``CampNav-v0`` in two checkouts, alternating processes, one harness.

    python benchmarks/single_env_compare.py BASELINE_ROOT [CANDIDATE_ROOT] [--rounds R]
                                            [--decisions N] [--repeats K] [--num-envs N]

Each round starts one process per checkout (``PYTHONPATH=ROOT``, the same interpreter, so
the same numpy / gymnasium), first the baseline, then the candidate (default: this
checkout). Each process times ``gym.make("camp_mujoco/CampNav-v0", scenario="thesis")``
with uniformly random actions (seed 0), resetting at episode end, after filling the
kinematic decision table (the backend's and, where there is one, the task model's): the best of ``--repeats`` runs of ``--decisions`` decisions [us
per decision]. The candidate's process, when its checkout has the native vector env, also
times ``gym.make_vec(..., num_envs=N, vectorization_mode="vector_entry_point")`` (best of
``--repeats`` x 40 steps) [us per robot decision]. One thread (``OMP_NUM_THREADS=1``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

_CHILD = r"""
import json, os, sys, time
import numpy as np
import gymnasium as gym
import camp_mujoco
from camp_mujoco.envs.camp_nav import HEADINGS_RAD  # noqa: F401

decisions, repeats, num_envs = (int(v) for v in sys.argv[1:4])
env = gym.make("camp_mujoco/CampNav-v0", scenario="thesis")
backend = env.unwrapped.backend
if hasattr(backend, "warm_up"):
    backend.warm_up(env.unwrapped.step_length)
model = getattr(env.unwrapped, "model", None)  # the task model's table (branch vector)
if model is not None:
    model.table.warm_up()
rng = np.random.default_rng(0)
env.reset(seed=0)
for _ in range(200):  # warm-up
    _, _, term, trunc, _ = env.step(int(rng.integers(8)))
    if term or trunc:
        env.reset()
best = float("inf")
for _ in range(repeats):
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(decisions):
        _, _, term, trunc, _ = env.step(int(rng.integers(8)))
        if term or trunc:
            env.reset()
    best = min(best, (time.perf_counter() - start) / decisions)
out = {"root": os.path.dirname(os.path.dirname(camp_mujoco.__file__)), "single_us": best * 1e6}
try:
    envs = gym.make_vec("camp_mujoco/CampNav-v0", num_envs=num_envs,
                        vectorization_mode="vector_entry_point", scenario="thesis")
except Exception:
    envs = None
if envs is not None:
    envs.model.table.warm_up()
    envs.reset(seed=0)
    for _ in range(10):
        envs.step(rng.integers(8, size=num_envs))
    vbest = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(40):
            envs.step(rng.integers(8, size=num_envs))
        vbest = min(vbest, (time.perf_counter() - start) / (40 * num_envs))
    out["vector_us"] = vbest * 1e6
print(json.dumps(out))
"""


def run(root: Path, args) -> dict:
    env = dict(os.environ, PYTHONPATH=str(root), OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", _CHILD, str(args.decisions), str(args.repeats),
                           str(args.num_envs)], env=env, cwd=str(root), check=True,
                          capture_output=True, text=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if Path(result["root"]).resolve() != root.resolve():
        raise SystemExit(f"imported camp_mujoco from {result['root']}, not {root}")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline", type=Path)
    parser.add_argument("candidate", type=Path, nargs="?",
                        default=Path(__file__).resolve().parent.parent)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--decisions", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--num-envs", type=int, default=256)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(f"| round | baseline CampNav-v0 [us] | candidate CampNav-v0 [us] | "
          f"candidate / baseline | vector N={args.num_envs} per robot [us] | "
          f"single / vector (candidate) | baseline single / vector |")
    print("|---|---|---|---|---|---|---|")
    for k in range(1, args.rounds + 1):
        base = run(args.baseline, args)
        cand = run(args.candidate, args)
        v = cand.get("vector_us", float("nan"))
        print(f"| {k} | {base['single_us']:.1f} | {cand['single_us']:.1f} | "
              f"{cand['single_us'] / base['single_us']:.2f} | {v:.2f} | "
              f"{cand['single_us'] / v:.1f}x | {base['single_us'] / v:.1f}x |", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
