"""Cost of the lidar scan and the action mask against CampNav-v0's decisions per second.

    python benchmarks/lidar_throughput.py [--decisions N] [--repeats R] [--beams B]
                                          [--scenario NAME] [--out FILE.md]

In one run, alternating ``--repeats`` times (the machine is shared; medians are reported):

- ``CampNav-v0`` with a random policy (seeded, reset at episode end): decisions/s;
- the same poses, one ``B``-beam scan each (the kinematic backend's lidar,
  `camp_mujoco.sim.lidar.KinematicLidar`): scans/s, and the scan's cost as a fraction of
  one decision (``decisions/s / scans/s``; the issue's bound is <= 0.30 at 32 beams);
- ``CampNav-v0`` with ``observe_scan=True`` and with ``action_mask=True``: decisions/s;
- the MuJoCo lidar (``mj_multiRay`` from the Husky's ``lidar`` site) at the same poses:
  scans/s, and the exact vectorised reference `cast_rays` for one pose at a time.

The kinematic decision tables (the backend's and the task model's, which the env steps
with) are filled before timing. The 1-minute load average before
and after goes into the result file.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym  # noqa: E402

import camp_mujoco  # noqa: E402,F401  (registers the envs)
from camp_mujoco.sim import make_backend  # noqa: E402
from camp_mujoco.sim.lidar import make_lidar  # noqa: E402
from camp_mujoco.world.lidar import LidarParams, cast_rays  # noqa: E402

from camp_mujoco.experiments.provenance import emit_report, machine_line  # noqa: E402


def env_rate(scenario: str, decisions: int, seed: int = 0, **kwargs) -> tuple[float, list]:
    """Decisions/s of CampNav-v0 under a random policy, and the poses it visited."""
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario, **kwargs)
    env.unwrapped.backend.warm_up(env.unwrapped.step_length)
    env.unwrapped.model.table.warm_up()  # the task model's table, which the env steps with
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    actions = rng.integers(8, size=decisions)
    poses = []
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, info = env.step(int(a))
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    # the visited poses, for the scans (outside the timed loop)
    env.reset(seed=seed)
    for a in actions[: min(decisions, 5000)]:
        _, _, terminated, truncated, info = env.step(int(a))
        poses.append(info["pose"])
        if terminated or truncated:
            env.reset()
    env.close()
    return decisions / elapsed, poses


def scan_rate(lidar, backend, poses, mujoco: bool) -> float:
    """Scans/s of ``lidar`` at ``poses`` (teleported; MuJoCo: qpos set, the scan's own
    ``mj_kinematics`` updates the site)."""
    if mujoco:
        d = backend.data
        setters = []
        for x, y, yaw in poses:
            setters.append((x, y, np.cos(yaw / 2), np.sin(yaw / 2)))
        start = time.perf_counter()
        for x, y, c, s in setters:
            d.qpos[0], d.qpos[1], d.qpos[3], d.qpos[6] = x, y, c, s
            lidar.scan()
        return len(poses) / (time.perf_counter() - start)
    start = time.perf_counter()
    for pose in poses:
        backend._pose = pose  # the kinematic lidar reads backend.pose only
        lidar.scan()
    return len(poses) / (time.perf_counter() - start)


def reference_rate(layout, poses, params) -> float:
    start = time.perf_counter()
    for pose in poses:
        cast_rays(layout, pose, params)
    return len(poses) / (time.perf_counter() - start)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--beams", type=int, default=32)
    parser.add_argument("--scenario", default="thesis")
    parser.add_argument("--out", default=None, help="write the table to this Markdown file")
    args = parser.parse_args(argv)
    params = LidarParams(beams=args.beams)
    load_before = os.getloadavg()[0]

    from camp_mujoco.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    kin = make_backend("kinematic", scenario.layout)
    kin.reset(*scenario.layout.start_region.center, 0.0)
    kin_lidar = make_lidar(kin, params)
    mj = make_backend("mujoco", scenario.layout)
    mj.reset(*scenario.layout.start_region.center, 0.0)
    mj_lidar = make_lidar(mj, params)

    rows = {k: [] for k in ("env", "scan", "env_scan", "env_mask", "mujoco", "reference")}
    for r in range(args.repeats):
        rate, poses = env_rate(args.scenario, args.decisions, seed=r)
        rows["env"].append(rate)
        rows["scan"].append(scan_rate(kin_lidar, kin, poses, mujoco=False))
        rows["env_scan"].append(env_rate(args.scenario, args.decisions, seed=r,
                                         observe_scan=True, lidar=params)[0])
        rows["env_mask"].append(env_rate(args.scenario, args.decisions // 4, seed=r,
                                         action_mask=True, lidar=params)[0])
        rows["mujoco"].append(scan_rate(mj_lidar, mj, poses, mujoco=True))
        rows["reference"].append(reference_rate(scenario.layout, poses[:1000], params))
        print(f"repeat {r + 1}/{args.repeats}: env {rate:.0f} decisions/s, scan "
              f"{rows['scan'][-1]:.0f} scans/s", flush=True)
    load_after = os.getloadavg()[0]
    med = {k: statistics.median(v) for k, v in rows.items()}
    rng = {k: (min(v), max(v)) for k, v in rows.items()}
    fraction = med["env"] / med["scan"]
    fractions = [e / s for e, s in zip(rows["env"], rows["scan"])]

    def cell(key: str) -> str:
        lo, hi = rng[key]
        return f"{med[key]:.0f} ({lo:.0f}-{hi:.0f})"

    command = "python benchmarks/lidar_throughput.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    lines = [
        f"# Lidar scan and action-mask cost against CampNav-v0 ({args.beams} beams)", "",
        f"Command: `{command.strip()}`", "",
        f"Machine: {machine_line()}; one process, one thread; 1-minute load average "
        f"{load_before:.2f} before and {load_after:.2f} after the run.",
        f"Scenario `{args.scenario}`, random policy (seed = repeat index), {args.decisions} "
        f"decisions per env timing ({args.decisions // 4} with the mask), scans at the first "
        f"{min(args.decisions, 5000)} visited poses; {args.repeats} alternating repeats, "
        "median (range).", "",
        "| what | rate [1/s] |",
        "|---|---|",
        f"| `CampNav-v0` decisions (no sensing) | {cell('env')} |",
        f"| kinematic lidar scans (`KinematicLidar.scan`) | {cell('scan')} |",
        f"| MuJoCo lidar scans (`MujocoLidar.scan`, `mj_multiRay` from the `lidar` site) | "
        f"{cell('mujoco')} |",
        f"| exact numpy reference `cast_rays`, one pose per call | {cell('reference')} |",
        f"| `CampNav-v0` decisions with `observe_scan=True` | {cell('env_scan')} |",
        f"| `CampNav-v0` decisions with `action_mask=True` (scan + mask) | {cell('env_mask')} |",
        "",
        f"**Scan cost per decision: {fraction:.2f}** of a `CampNav-v0` decision (ratio of the "
        f"medians; per repeat {min(fractions):.2f}-{max(fractions):.2f}); bound <= 0.30.",
        f"With the scan in the observation the env runs at "
        f"{med['env_scan'] / med['env']:.2f} of its speed; with the action mask at "
        f"{med['env_mask'] / med['env']:.2f}.",
    ]
    return emit_report(lines, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
