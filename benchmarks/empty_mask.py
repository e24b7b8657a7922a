"""Poses where the lidar mask blocks every heading: which heading is the least bad?

    python benchmarks/empty_mask.py [--poses N] [--seed S] [--scenarios a,b] [--out FILE.md]

Per scenario, ``N`` poses (x, y, yaw) are drawn uniformly over the hall (seeded), those
inside an obstacle dropped. At each pose the default lidar (32 beams, no noise) is cast on
the kinematic backend and `ActionMasker.clearances` computed; where no heading is clear
(the mask ``CampNav-v0`` emits is all zeros) every one of the 8 headings is stepped for one
decision from that pose in ``CampNav-v0`` and its collision recorded. The table compares
the heading of largest clearance (what ``empty_mask="least_bad"`` allows) with a uniformly
random heading (what a learner that falls back to "all headings" draws while exploring).

Uniform poses are not the poses a learner visits; the table says how often the rule is
right where the mask is empty, not how often a learner meets an empty mask.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym  # noqa: E402

import camp_mujoco  # noqa: E402,F401
from camp_mujoco.experiments.provenance import emit_report, machine_line  # noqa: E402
from camp_mujoco.scenario import list_scenarios  # noqa: E402
from camp_mujoco.sim.lidar import make_lidar  # noqa: E402


def probe(scenario: str, poses: int, seed: int) -> dict:
    """Counts over ``poses`` uniform poses of ``scenario`` (see the module docstring)."""
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario, action_mask=True)
    u = env.unwrapped
    env.reset(seed=seed)
    backend, masker, layout = u.backend, u.sensing.masker, u.layout
    lidar = make_lidar(backend, u.lidar)
    rng = np.random.default_rng(seed)
    free = empty = best_hits = all_hits = best_only = 0
    for _ in range(poses):
        pose = (rng.uniform(0.0, layout.width), rng.uniform(0.0, layout.depth),
                rng.uniform(-np.pi, np.pi))
        if layout.in_collision(np.array([pose[:2]]))[0]:
            continue
        free += 1
        backend.set_pose(pose)
        clearance = masker.clearances(pose, lidar.scan())
        if (clearance >= 0).any():
            continue
        empty += 1
        collided = []
        for action in range(len(clearance)):
            env.reset(options={"start": pose})
            collided.append(bool(env.step(action)[4]["collided"]))
        best = int(np.argmax(clearance))
        best_hits += collided[best]
        all_hits += sum(collided)
        best_only += (not collided[best]) and sum(not c for c in collided) == 1
    env.close()
    return {"free": free, "empty": empty, "best_hits": best_hits,
            "random_rate": all_hits / (8 * empty) if empty else float("nan"),
            "best_only": best_only}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenarios", default=",".join(list_scenarios()))
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    t0, load = time.perf_counter(), os.getloadavg()[0]
    lines = [
        "# Empty action masks: the least-bad heading against a random one", "",
        "Command: `" + " ".join(["python benchmarks/empty_mask.py",
                                 *(argv if argv is not None else sys.argv[1:])]) + "`", "",
        f"Machine: {machine_line()}; 1-minute load average {load:.2f} at the start.",
        f"{args.poses} uniform poses per scenario (seed {args.seed}), kinematic backend, "
        "default lidar and mask margin. At each pose with an all-zero mask every heading is "
        "stepped once; a collision is the env's `collided`.", "",
        "| scenario | free poses | all-zero masks | least-bad heading collides | random "
        "heading collides | least-bad is the only safe heading |",
        "|---|---|---|---|---|---|",
    ]
    totals = np.zeros(3)
    for scenario in args.scenarios.split(","):
        r = probe(scenario, args.poses, args.seed)
        n = r["empty"]
        totals += (n, r["best_hits"], r["random_rate"] * n if n else 0.0)
        rate = f"{r['best_hits']}/{n} ({r['best_hits'] / n:.2f})" if n else "-"
        lines.append(f"| {scenario} | {r['free']} | {n} | {rate} | "
                     f"{r['random_rate']:.2f} | {r['best_only']} |")
        print(lines[-1], flush=True)
    n, best, rand = totals
    if n:
        lines.append(f"| all | | {int(n)} | {int(best)}/{int(n)} ({best / n:.2f}) | "
                     f"{rand / n:.2f} | |")
    lines += ["", f"Wall time {time.perf_counter() - t0:.0f} s."]
    return emit_report(lines, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
