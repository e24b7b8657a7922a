"""Cost of one `ActionMasker.clearances` call: this tree's code against an earlier commit's.

    python benchmarks/action_mask_speed.py [--baseline REV] [--poses N] [--repeats R]
                                           [--scenarios a,b] [--out FILE.md]

Per scenario: ``N`` poses of a masked random walk on ``CampNav-v0`` (seed 0, episodes
restart at random starts) with the exact 32-beam scan at each; the env's masker and the
same masker built from ``camp_mujoco/envs/action_mask.py`` as it was at git revision
``REV`` (read with ``git show``, so run this inside the repository) compute the clearances
of every pose, alternating ``R`` times (the machine is shared: the ratio of the two in the
same repeat is what is compared; medians are reported). Both must return the same
clearances bit for bit, or the script fails. The 1-minute load average before and after
goes into the result file.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym  # noqa: E402

import camp_mujoco  # noqa: E402,F401
from camp_mujoco.experiments.provenance import emit_report, machine_line  # noqa: E402
from camp_mujoco.scenario import list_scenarios  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def baseline_module(rev: str):
    """``camp_mujoco/envs/action_mask.py`` at git revision ``rev`` as a module."""
    try:
        text = subprocess.run(["git", "show", f"{rev}:camp_mujoco/envs/action_mask.py"],
                              cwd=ROOT, check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise SystemExit(f"--baseline {rev}: cannot read action_mask.py at that revision "
                         f"({exc})") from None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "action_mask_baseline.py"
        path.write_text(text)
        spec = importlib.util.spec_from_file_location("action_mask_baseline", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    return module


def visited(scenario: str, n: int):
    """The env's masker and ``n`` (pose, ranges) pairs of a masked random walk."""
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario, action_mask=True)
    u = env.unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    samples = []
    for _ in range(n):
        samples.append((np.array(u.backend.pose, float), u.sensing.scan(u.np_random)))
        allowed = np.flatnonzero(u.action_masks())
        _, _, terminated, truncated, _ = env.step(int(rng.choice(allowed)))
        if terminated or truncated:
            env.reset()
    masker = u.sensing.masker
    env.close()
    return masker, samples


def per_call_us(masker, samples) -> float:
    start = time.perf_counter()
    for pose, ranges in samples:
        masker.clearances(pose, ranges)
    return (time.perf_counter() - start) / len(samples) * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="fdfa568", metavar="REV")
    parser.add_argument("--poses", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scenarios", default=",".join(list_scenarios()))
    parser.add_argument("--out", default=None, help="write the table to this Markdown file")
    args = parser.parse_args(argv)
    old_mod = baseline_module(args.baseline)
    load_before = os.getloadavg()[0]
    rows = []
    for scenario in [s for s in args.scenarios.split(",") if s]:
        new, samples = visited(scenario, args.poses)
        old = old_mod.ActionMasker(new.robot_params, new.step_length, new.lidar, new.headings,
                                   new.robot_radius, margin=new.margin,
                                   grid_resolution=new.grid_resolution, lags=new.lags,
                                   link_m=new.link_m)
        for pose, ranges in samples:  # same values, and both bin caches warm
            a, b = old.clearances(pose, ranges), new.clearances(pose, ranges)
            if not np.array_equal(a, b):
                raise SystemExit(f"{scenario}: clearances differ at pose {pose}: {a} vs {b}")
        times = {"old": [], "new": []}
        for _ in range(args.repeats):
            times["old"].append(per_call_us(old, samples))
            times["new"].append(per_call_us(new, samples))
        ratios = [o / n for o, n in zip(times["old"], times["new"])]
        rows.append((scenario, statistics.median(times["old"]), statistics.median(times["new"]),
                     statistics.median(ratios), min(ratios), max(ratios)))
        print(f"{scenario}: {rows[-1][1]:.0f} -> {rows[-1][2]:.0f} us per call", flush=True)
    load_after = os.getloadavg()[0]
    command = "python benchmarks/action_mask_speed.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    lines = [
        "# Cost of `ActionMasker.clearances`: this code against an earlier revision", "",
        f"Command: `{command.strip()}`", "",
        f"Machine: {machine_line()}; one process, one thread; 1-minute load average "
        f"{load_before:.2f} before and {load_after:.2f} after the run.",
        f"Per scenario {args.poses} poses of a masked random walk (seed 0), exact 32-beam "
        f"scans, the env's masker (grid check on); baseline = `action_mask.py` at "
        f"`{args.baseline}`; both gave bit-identical clearances at every pose. "
        f"{args.repeats} alternating repeats, median [us per call] and the per-repeat ratio.",
        "",
        "| scenario | baseline [us] | this code [us] | speed-up (median, range) |",
        "|---|---|---|---|",
    ]
    lines += [f"| {s} | {o:.0f} | {n:.0f} | {r:.2f} ({lo:.2f}-{hi:.2f}) |"
              for s, o, n, r, lo, hi in rows]
    return emit_report(lines, args.out)


if __name__ == "__main__":
    raise SystemExit(main())
