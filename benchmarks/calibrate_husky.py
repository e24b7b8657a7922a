"""Calibrate the Husky skid-steer model in MuJoCo and record the result.

    python benchmarks/calibrate_husky.py [--out benchmarks/results/physics_calibration.md]

Measures (see camp_mujoco/sim/calibrate.py): the open-loop yaw-rate ratio with the ideal
track, the effective track multiplier that makes commanded and achieved yaw rate agree, the
ratio after calibration, the kinematic backend's identified lags, and the closed-loop 90
degree heading step response in both backends. The numbers printed here are the ones
written into RobotParams (camp_mujoco/robot/params.py), camp_mujoco.sim.KINEMATIC_LAG and
models/husky/README.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import camp_mujoco  # noqa: E402,F401  (MUJOCO_GL=egl before mujoco)
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from camp_mujoco.experiments.provenance import cpu_model  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402

from camp_mujoco.sim.calibrate import CALIBRATION_COMMANDS, run_calibration  # noqa: E402
from camp_mujoco.robot.params import RobotParams  # noqa: E402



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write the Markdown report here too")
    args = ap.parse_args()
    t0 = time.perf_counter()
    p = RobotParams()
    r = run_calibration(p)
    lines = [
        "# Husky calibration in MuJoCo",
        "",
        f"Command: `python benchmarks/calibrate_husky.py`; mujoco {mujoco.__version__}, "
        f"CPU {cpu_model()}; runtime {time.perf_counter() - t0:.1f} s.",
        "",
        "## Effective track multiplier (open loop, 5 s holds, mean gyro yaw rate over the last 2.5 s)",
        "",
        "| v [m/s] | omega cmd [rad/s] | ratio, ideal track (m = 1) | ratio, calibrated (m = "
        f"{r.track_multiplier}) |",
        "|---|---|---|---|",
    ]
    for (v, w), b, a in zip(CALIBRATION_COMMANDS, r.ratio_before, r.ratio_after):
        lines.append(f"| {v:.1f} | {w:+.1f} | {b:.3f} | {a:.3f} |")
    lines += [
        f"| **mean** | | **{r.ratio_before.mean():.3f}** | **{r.ratio_after.mean():.3f}** |",
        "",
        "Iterations: " + ", ".join(f"m={h['multiplier']:.3f} -> mean ratio {h['mean_ratio']:.3f}"
                                   for h in r.history),
        "",
        f"**Calibrated track multiplier: {r.track_multiplier}** (effective track "
        f"{p.track * r.track_multiplier:.3f} m).",
        "",
        "## Heading step response (closed loop, 90 deg from rest, step length 1 m)",
        "",
        "| backend | rise to 90 % [s] | settling to +-2 deg [s] | overshoot [deg] | final error [deg] |",
        "|---|---|---|---|---|",
    ]
    for s in (r.step_mujoco, r.step_kinematic):
        lines.append(f"| {s.backend} | {s.rise_time_s:.2f} | {s.settling_time_s:.2f} | "
                     f"{s.overshoot_deg:.2f} | {s.final_error_deg:+.2f} |")
    lines += [
        "",
        "## Kinematic backend lags (grid search on per-decision agreement)",
        "",
        "| lag_v [s] | lag_omega [s] | mean end position error [m] | mean heading error [deg] |",
        "|---|---|---|---|",
    ]
    for lv, lw, pe, ye in r.lags["table"]:
        mark = " **best**" if (lv, lw) == (r.lags["lag_v_s"], r.lags["lag_omega_s"]) else ""
        lines.append(f"| {lv:.3f} | {lw:.3f} | {pe:.4f} | {np.degrees(ye):.2f}{mark} |")
    lines += ["", f"Identified: lag_v_s = {r.lags['lag_v_s']}, lag_omega_s = {r.lags['lag_omega_s']}",
              ""]
    text = "\n".join(lines)
    print(text)
    if args.out:
        atomic_write_text(args.out, text)


if __name__ == "__main__":
    main()
