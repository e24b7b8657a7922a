"""Physics throughput, backend cost, kinematic-vs-MuJoCo agreement and render speed.

    python benchmarks/physics_throughput.py [--scenario default] [--out FILE.md]

All numbers are measured in this one run (single process, one thread for physics):

1. raw ``mj_step``/s of the scenario's warehouse scene: the MuJoCo backend's decisions
   are each replayed right after they ran (start state + wheel commands per tick) with
   bare ``mujoco.mj_step(m, d, 10)`` calls, so raw and backend run the same physics
   under the same load;
2. decisions/s of each backend on random compass decisions (step 1 m; a collision resets
   the robot to a random free start, outside the timing);
3. the MuJoCo backend's cost relative to raw ``mj_step`` for the same number of physics
   steps: ``overhead = t_backend / (t_raw_per_step * physics_steps) - 1`` (target < 25 %),
   measured in interleaved rounds (median reported) because the machine is shared; both
   wall-clock and process-CPU-time ratios are given;
4. kinematic-vs-MuJoCo agreement (`camp_mujoco.sim.agreement.compare_backends`);
5. off-screen render fps at 640 x 480 for the follow and top-down cameras, shadows and
   MSAA off (the default), and with shadows + 4x MSAA for comparison.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import camp_mujoco  # noqa: E402,F401  (sets MUJOCO_GL=egl before mujoco is imported)
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from camp_mujoco.experiments.provenance import cpu_model  # noqa: E402
from camp_mujoco.files.atomic import atomic_write_text  # noqa: E402

from camp_mujoco.scenario import load_scenario  # noqa: E402
from camp_mujoco.sim import KINEMATIC_LAG, make_backend  # noqa: E402
from camp_mujoco.sim.agreement import compare_backends  # noqa: E402



_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


def run_decisions(b, n: int, rng, raw: list | None = None) -> tuple[float, float, int]:
    """Wall time, CPU time and control ticks of n random compass decisions. With ``raw``
    (MuJoCo) every decision is immediately replayed from its start state with bare
    ``mj_step`` calls (same wheel commands), timed, and the replay's (wall, CPU, steps)
    appended to ``raw``; the backend then continues from its own end state. Timing the
    two side by side keeps them under the same machine load."""
    lay = b.layout
    x, y = lay.sample_free(rng, 1)[0]
    b.reset(x, y, rng.uniform(-math.pi, math.pi))
    wall = cpu = 0.0
    ticks = 0
    headings = rng.integers(0, 8, n) * (math.pi / 4)
    for h in headings:
        if raw is not None:
            state = np.empty(mujoco.mj_stateSize(b.model, _STATE))
            mujoco.mj_getState(b.model, b.data, state, _STATE)
            b.ctrl_log = []
        t0, c0 = time.perf_counter(), time.process_time()
        r = b.step_decision(float(h), 1.0)
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
        ticks += len(r.times)
        if raw is not None:
            end = np.empty_like(state)
            mujoco.mj_getState(b.model, b.data, end, _STATE)
            raw.append(raw_replay(b, [(state, b.ctrl_log)]))
            mujoco.mj_setState(b.model, b.data, end, _STATE)
            mujoco.mj_forward(b.model, b.data)
            b.ctrl_log = None
        if r.collided:
            x, y = lay.sample_free(rng, 1)[0]
            b.reset(x, y, rng.uniform(-math.pi, math.pi))
    return wall, cpu, ticks


def raw_replay(b, record) -> tuple[float, float, int]:
    """Replay the recorded decisions with bare ``mj_step(m, d, substeps)`` calls (only the
    four ctrl values are set between them); wall time, CPU time, physics steps."""
    m, d = b.model, b.data
    sub = b.params.substeps
    wall = cpu = 0.0
    steps = 0
    for state, ctrl in record:
        mujoco.mj_setState(m, d, state, _STATE)
        t0, c0 = time.perf_counter(), time.process_time()
        for wl, wr in ctrl:
            d.ctrl[:] = (wl, wl, wr, wr)
            mujoco.mj_step(m, d, sub)
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
        steps += sub * len(ctrl)
    return wall, cpu, steps


def render_fps(b, camera: str, frames: int, bursts: int = 5) -> tuple[float, float]:
    """(median, best) fps over ``bursts`` bursts of ``frames`` renders. The machine is
    shared, so the best burst is the closest estimate of the uncontended speed."""
    b.render(camera, 640, 480)
    fps = []
    for _ in range(bursts):
        t0 = time.perf_counter()
        for _ in range(frames):
            b.render(camera, 640, 480)
        fps.append(frames / (time.perf_counter() - t0))
    return statistics.median(fps), max(fps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--mujoco-decisions", type=int, default=60)
    ap.add_argument("--kinematic-decisions", type=int, default=3000)
    ap.add_argument("--frames", type=int, default=30, help="frames per render burst")
    ap.add_argument("--out", default=None, help="write the Markdown report here too")
    ap.add_argument("--png-dir", default=None,
                    help="write physics_render_{follow,top_down,overview}.png here")
    args = ap.parse_args()

    load0 = os.getloadavg()
    sc = load_scenario(args.scenario)
    rng = np.random.default_rng(0)
    mj = make_backend("mujoco", sc.layout, base_stations=sc.base_stations,
                      radio_map=sc.radio_map)
    kin = make_backend("kinematic", sc.layout)
    kin_exact = make_backend("kinematic", sc.layout, exact=True)
    t0 = time.perf_counter()
    kin.warm_up(1.0)
    warm_s = time.perf_counter() - t0
    p = mj.params
    sub = p.substeps

    rounds = []
    for _ in range(args.rounds):
        raw = []
        mw, mc, ticks = run_decisions(mj, args.mujoco_decisions, rng, raw)
        rw, rc, steps = (sum(r[i] for r in raw) for i in range(3))
        assert steps == ticks * sub
        kw, kc, kticks = run_decisions(kin, args.kinematic_decisions, rng)
        ew, ec, _ = run_decisions(kin_exact, max(20, args.kinematic_decisions // 100), rng)
        rounds.append({
            "raw_steps_per_s": steps / rw, "raw_steps_per_cpu_s": steps / rc,
            "mujoco_dec_per_s": args.mujoco_decisions / mw,
            "mujoco_ticks": ticks,
            "overhead_wall": mw / rw - 1.0, "overhead_cpu": mc / rc - 1.0,
            "kin_dec_per_s": args.kinematic_decisions / kw,
            "kin_dec_per_cpu_s": args.kinematic_decisions / kc,
            "kin_us_per_dec": 1e6 * kw / args.kinematic_decisions,
            "exact_dec_per_s": max(20, args.kinematic_decisions // 100) / ew,
        })
    med = {k: statistics.median(r[k] for r in rounds) for k in rounds[0]}

    agree = compare_backends(p, n_sequences=5, decisions=10, seed=0).summary()
    agree0 = compare_backends(p, n_sequences=5, decisions=10, seed=0,
                              kinematic_opts={"lag_v_s": 0.0, "lag_omega_s": 0.0}).summary()

    load_render = os.getloadavg()[0]
    fps = {cam: render_fps(mj, cam, args.frames) for cam in ("follow", "top_down")}
    if args.png_dir:
        # a fixed, recognisable pose for the committed pictures
        start = sc.layout.start_region.center
        mj.reset(*start, math.pi / 4)
        for _ in range(3):
            mj.step_decision(math.pi / 4, 1.0)
        for cam in ("follow", "top_down", "overview"):
            mj.save_png(Path(args.png_dir) / f"physics_render_{cam}.png", cam)
    mj.close()
    with make_backend("mujoco", sc.layout, radio_map=sc.radio_map, shadows=True, msaa=4) as hq:
        hq.reset(*sc.layout.sample_free(np.random.default_rng(2), 1)[0], 0.0)
        fps_hq = {cam: render_fps(hq, cam, max(5, args.frames // 6), bursts=3)
                  for cam in ("follow", "top_down")}
    kin.close()
    kin_exact.close()

    L = [
        "# Physics throughput (camp-mujoco)",
        "",
        f"Command: `python benchmarks/physics_throughput.py {' '.join(sys.argv[1:])}` "
        f"(scenario `{sc.name}`, {sc.layout.width:g} x {sc.layout.depth:g} m, "
        f"{len(sc.layout.obstacles)} obstacles, model ngeom={mj.model.ngeom}).",
        "",
        f"Machine: {cpu_model()}, {os.cpu_count()} cores (shared with other jobs; load "
        f"average at start {load0[0]:.2f}); Python {platform.python_version()}, mujoco "
        f"{mujoco.__version__}, MUJOCO_GL={os.environ.get('MUJOCO_GL')}.",
        "",
        f"Physics: implicitfast, dt = {p.physics_timestep} s, elliptic cones; control "
        f"{p.control_rate_hz:g} Hz ({sub} physics steps per tick); one decision = "
        f"{p.decision_duration_s:g} s = {p.ticks_per_decision} ticks = "
        f"{p.ticks_per_decision * sub} physics steps.",
        "",
        f"## Throughput (median of {args.rounds} interleaved rounds)",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| raw mj_step/s (wall) | {med['raw_steps_per_s']:,.0f} |",
        f"| raw mj_step/s (process CPU) | {med['raw_steps_per_cpu_s']:,.0f} |",
        f"| MuJoCo backend decisions/s | {med['mujoco_dec_per_s']:.1f} |",
        f"| MuJoCo backend overhead vs raw mj_step, same steps (wall) | "
        f"{100 * med['overhead_wall']:+.1f} % |",
        f"| MuJoCo backend overhead vs raw mj_step, same steps (CPU) | "
        f"{100 * med['overhead_cpu']:+.1f} % |",
        f"| kinematic backend decisions/s (wall) | {med['kin_dec_per_s']:,.0f} |",
        f"| kinematic backend decisions/s (process CPU) | {med['kin_dec_per_cpu_s']:,.0f} |",
        f"| kinematic (table) time per decision after warm-up (wall) | "
        f"{med['kin_us_per_dec']:.1f} us |",
        f"| kinematic exact per-tick loop decisions/s (wall) | {med['exact_dec_per_s']:,.0f} |",
        f"| kinematic table warm-up (all 721 bins, step 1 m) | {warm_s:.2f} s |",
        f"| kinematic speed-up over MuJoCo | {med['kin_dec_per_s'] / med['mujoco_dec_per_s']:.0f}x |",
        "",
        "Per round: " + "; ".join(
            f"raw {r['raw_steps_per_s']:,.0f}/s, mujoco {r['mujoco_dec_per_s']:.1f} dec/s "
            f"(overhead {100 * r['overhead_wall']:+.1f} % wall / {100 * r['overhead_cpu']:+.1f} % "
            f"CPU), kinematic {r['kin_dec_per_s']:,.0f} dec/s" for r in rounds),
        "",
        "## Kinematic vs MuJoCo agreement",
        "",
        "5 random sequences x 10 decisions (compass or random headings, step 1 m), empty "
        "40 m hall. Per decision: kinematic placed at MuJoCo's pose (both at rest) at the decision start; "
        "open loop: both run the whole sequence on their own.",
        "",
        f"| metric | identified lags {KINEMATIC_LAG} | no lag (pure unicycle) |",
        "|---|---|---|",
    ]
    for k in agree:
        L.append(f"| {k} | {agree[k]:.4f} | {agree0[k]:.4f} |")
    L += [
        "",
        "## Off-screen rendering, 640 x 480 (fps, wall clock, median / best of 5 bursts of "
        f"{args.frames} frames)",
        "",
        f"Load average before rendering: {load_render:.2f} on {os.cpu_count()} cores "
        "(llvmpipe renders on the CPU, so other jobs on the machine slow it down).",
        "",
        "| camera | shadows off, MSAA off (default) | shadows on, 4x MSAA |",
        "|---|---|---|",
    ]
    for cam in fps:
        L.append(f"| {cam} | {fps[cam][0]:.0f} / {fps[cam][1]:.0f} | "
                 f"{fps_hq[cam][0]:.0f} / {fps_hq[cam][1]:.0f} |")
    L.append("")
    text = "\n".join(L)
    print(text)
    if args.out:
        atomic_write_text(args.out, text)


if __name__ == "__main__":
    main()
