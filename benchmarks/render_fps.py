"""Off-screen render speed at 640 x 480: the default (shadows and MSAA off) against shadows
+ 4x MSAA, measured and reported, never asserted (a shared machine decides the numbers).

    python benchmarks/render_fps.py [--frames 30] [--out benchmarks/results/render_fps.md]

Prints, and with ``--out`` writes, per camera the median and best fps of 5 bursts for both
settings and their ratio, with the load average and the machine. This replaces the test
that asserted ``fps > 15`` and ``default > 3 x shadows+MSAA`` (issue #15 item 24).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from camp_mujoco.experiments.provenance import machine_line  # noqa: E402
from physics_throughput import render_fps  # noqa: E402  (one implementation of the burst timing)


def measure(scenario: str, frames: int, bursts: int) -> list[dict]:
    from camp_mujoco.scenario import load_scenario
    from camp_mujoco.sim import make_backend

    sc = load_scenario(scenario)
    x, y = sc.layout.start_region.center
    rows = []
    for camera in ("follow", "top_down"):
        with make_backend("mujoco", sc.layout, radio_map=sc.radio_map) as fast:
            fast.reset(x, y, 0.0)
            default = render_fps(fast, camera, frames, bursts)
        with make_backend("mujoco", sc.layout, radio_map=sc.radio_map, shadows=True,
                          msaa=4) as slow:
            slow.reset(x, y, 0.0)
            fancy = render_fps(slow, camera, max(5, frames // 6), bursts)
        rows.append({"camera": camera, "default": default, "shadows_msaa4": fancy,
                     "ratio": default[0] / fancy[0]})
    return rows


def report(rows: list[dict], scenario: str, frames: int, load: float) -> str:
    lines = [
        "# Off-screen render speed, 640 x 480",
        "",
        f"Command: `python benchmarks/render_fps.py --scenario {scenario} --frames {frames}`",
        f"Machine: {machine_line()}; load average before the run {load:.2f} "
        "(llvmpipe renders on the CPU, so other jobs slow it down).",
        "",
        "| camera | default fps (median / best) | shadows + 4x MSAA fps (median / best) | "
        "ratio of medians |",
        "|---|---|---|---|",
    ]
    for r in rows:
        (dm, db), (sm, sb) = r["default"], r["shadows_msaa4"]
        lines.append(f"| {r['camera']} | {dm:.1f} / {db:.1f} | {sm:.1f} / {sb:.1f} | "
                     f"{r['ratio']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="thesis")
    ap.add_argument("--frames", type=int, default=30, help="renders per burst (default 30)")
    ap.add_argument("--bursts", type=int, default=5)
    ap.add_argument("--out", default=None, help="also write the table to this .md file")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    text = report(measure(args.scenario, args.frames, args.bursts), args.scenario,
                  args.frames, load)
    print(text, end="")
    if args.out:
        from camp_mujoco.files.atomic import atomic_write_text

        atomic_write_text(args.out, text)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
