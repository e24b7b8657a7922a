"""The lidar action mask on every shipped scenario: collisions, allowed headings, agreement.

    python benchmarks/action_mask_check.py [--decisions N] [--mujoco-decisions M]
                                           [--out FILE.md]

Per scenario, on ``CampNav-v0`` (kinematic) with ``action_mask=True``:

- a uniformly random policy over the allowed headings for ``N`` decisions (seed 0,
  episodes restart at random starts): collisions, empty masks, mean allowed headings;
- the same number of decisions of a uniformly random policy over all 8 headings
  (the mask ignored): collisions, for contrast;

and on ``CampNavMujoco-v0`` for ``M`` decisions of the masked random policy: MuJoCo
collisions, and at each decision the mask of the kinematic lidar at the MuJoCo pose
against the MuJoCo lidar's (agreement count, largest range difference).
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
from camp_mujoco.scenario import list_scenarios  # noqa: E402
from camp_mujoco.sim import make_backend  # noqa: E402
from camp_mujoco.sim.lidar import make_lidar  # noqa: E402

from camp_mujoco.experiments.provenance import emit_report, machine_line  # noqa: E402


def random_walk(scenario: str, decisions: int, masked: bool, seed: int = 0) -> dict:
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario, action_mask=True)
    rng = np.random.default_rng(seed)
    _, info = env.reset(seed=seed)
    collisions = empty = allowed = episodes = 0
    for _ in range(decisions):
        mask = info["action_mask"]
        allowed += int(mask.sum())
        empty += not mask.any()
        choices = np.flatnonzero(mask) if masked and mask.any() else np.arange(8)
        _, _, terminated, truncated, info = env.step(int(rng.choice(choices)))
        collisions += info["collided"]
        if terminated or truncated:
            episodes += 1
            _, info = env.reset()
    env.close()
    return {"collisions": collisions, "empty": empty, "allowed": allowed / decisions,
            "episodes": episodes}


def mujoco_agreement(scenario: str, decisions: int, seed: int = 0) -> dict:
    env = gym.make("camp_mujoco/CampNavMujoco-v0", scenario=scenario, action_mask=True)
    u = env.unwrapped
    kin = make_backend("kinematic", u.layout)
    kin.reset(*u.layout.start_region.center, 0.0)
    kin_lidar = make_lidar(kin, u.lidar)
    rng = np.random.default_rng(seed)
    _, info = env.reset(seed=seed)
    agree = collisions = 0
    worst = 0.0
    for _ in range(decisions):
        kin.set_pose(u.backend.pose)
        ranges = kin_lidar.scan()
        worst = max(worst, float(np.abs(ranges - u.sensing.scan(u.np_random)).max()))
        agree += int(np.array_equal(u.sensing.masker.mask(u.backend.pose, ranges),
                                    info["action_mask"]))
        mask = info["action_mask"]
        choices = np.flatnonzero(mask) if mask.any() else np.arange(8)
        _, _, terminated, truncated, info = env.step(int(rng.choice(choices)))
        collisions += info["collided"]
        if terminated or truncated:
            _, info = env.reset()
    env.close()
    return {"agree": agree, "worst": worst, "collisions": collisions}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=10_000)
    parser.add_argument("--mujoco-decisions", type=int, default=100)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    t0, load = time.perf_counter(), os.getloadavg()[0]
    lines = [
        "# The lidar action mask on the shipped scenarios", "",
        "Command: `" + " ".join(["python benchmarks/action_mask_check.py",
                                 *(argv if argv is not None else sys.argv[1:])]) + "`", "",
        f"Machine: {machine_line()}; 1-minute load average {load:.2f} at the start.",
        "Default lidar (32 beams, 360 deg, 10 m, no noise), default mask margin (0.05 m + "
        "the 0.18 m beam-gap allowance). Random policies seeded 0; episodes restart at "
        "random starts.", "",
        f"| scenario | masked random: collisions in {args.decisions} | empty masks | mean "
        f"allowed headings | unmasked random: collisions in {args.decisions} | MuJoCo masked "
        f"random: collisions in {args.mujoco_decisions} | kinematic = MuJoCo mask | largest "
        "range difference [m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for scenario in list_scenarios():
        masked = random_walk(scenario, args.decisions, masked=True)
        blind = random_walk(scenario, args.decisions, masked=False)
        mj = mujoco_agreement(scenario, args.mujoco_decisions)
        lines.append(
            f"| {scenario} | {masked['collisions']} | {masked['empty']} | "
            f"{masked['allowed']:.2f} | {blind['collisions']} | {mj['collisions']} | "
            f"{mj['agree']}/{args.mujoco_decisions} | {mj['worst']:.1e} |")
        print(lines[-1], flush=True)
    lines += ["", f"Wall time {time.perf_counter() - t0:.0f} s."]
    return emit_report(lines, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
