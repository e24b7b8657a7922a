"""Video encoding speed per encoder, and the wall time of ``camp video`` at 10 fps against
the previous 2 fps default, measured in one run.

    python benchmarks/video_encode.py [--clip-decisions 4] [--rounds 2] [--baseline-ref main]
                                      [--out benchmarks/results/video_encode.md]

1. Encode frames/s of one clip through each writer of ``camp_mujoco.recording.video``: OpenCV
   VP9 (libvpx's default settings, the no-extra fallback), PyAV VP9 with the real-time
   settings (``deadline=realtime``, ``cpu-used=8``, ``row-mt=1``, ``crf=32``), PyAV H.264
   (libx264 ``veryfast``, ``crf=23``), and OpenCV VP8 for reference. The clip is
   ``--clip-decisions`` decisions of the A* planner from (8, 6, 0) in the MuJoCo env,
   1280 x 480, 10 frames per simulated second (`ContinuousFrames`, view ``follow+map``),
   held in memory; only ``write`` + ``close`` are timed.
2. Total wall time of the ``camp video`` command (a fresh process each; includes start-up,
   the A* plan, physics, rendering and encoding) for the same A* rollout from (8, 6, 0)
   to the goal, 1280 x 480: this tree at its defaults (10 fps, ``.webm`` through PyAV
   VP9 real-time; and ``.mp4`` H.264), against the ``--baseline-ref`` tree (``git
   archive``; on ``main`` before issue #17: 6 frames per 3 s decision = 2 fps, the camera
   rendered at decision ends, OpenCV VP9). ``--rounds`` interleaved rounds (the machine is
   shared, so the order alternates); each run's time and the medians are reported, never
   asserted.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("MUJOCO_GL", "egl")

from camp_mujoco.experiments.provenance import machine_line  # noqa: E402

START = "8,6,0"
WRITERS = [  # (label, suffix, encoder); the writer's name comes from the writer itself
    ("OpenCV VP9 (libvpx defaults; no extra)", ".webm", "opencv"),
    ("PyAV VP9 real-time (default with the video extra)", ".webm", "pyav"),
    ("PyAV H.264 libx264 veryfast", ".mp4", "pyav"),
]


def _clip(decisions: int) -> list:
    import gymnasium as gym

    import camp_mujoco  # noqa: F401
    from camp_mujoco.envs.rendering import ContinuousFrames
    from camp_mujoco.planners.astar import AStarPolicy

    env = ContinuousFrames(gym.make("camp_mujoco/CampNavMujoco-v0", scenario="default",
                                    render_mode="rgb_array", render_view="follow+map",
                                    render_width=1280, render_height=480), fps=10)
    policy = AStarPolicy(env)
    obs, _ = env.reset(seed=0, options={"start": tuple(float(v) for v in START.split(","))})
    env.render()  # the start frame is not part of the clip
    frames = []
    for _ in range(decisions):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        frames += env.render()
        if terminated or truncated:
            break
    env.close()
    return frames


def _encode(frames, suffix: str, encoder: str, fourcc_vp8: bool = False) -> dict:
    import cv2

    from camp_mujoco.recording.video import open_video_writer

    h, w = frames[0].shape[:2]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"clip{suffix}"
        began = time.perf_counter()
        if fourcc_vp8:
            writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"VP80"), 10.0, (w, h))
            for f in frames:
                writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
            writer.release()
            name = "opencv:vp8"
        else:
            writer = open_video_writer(path, 10.0, (w, h), encoder)
            for f in frames:
                writer.write(f)
            writer.close()
            name = writer.name
        seconds = time.perf_counter() - began
        size = path.stat().st_size
    return {"name": name, "seconds": seconds, "fps": len(frames) / seconds, "bytes": size}


def _package_dir(pythonpath: Path, cwd: Path) -> Path:
    """Where ``camp_mujoco`` is imported from with this PYTHONPATH (``python -m`` puts the
    working directory first on sys.path, so the runs start in a scratch directory)."""
    env = dict(os.environ, PYTHONPATH=str(pythonpath), MUJOCO_GL="egl")
    out = subprocess.run([sys.executable, "-c", "import camp_mujoco; print(camp_mujoco.__file__)"],
                         env=env, cwd=cwd, check=True, capture_output=True, text=True)
    return Path(out.stdout.strip()).parent


def _camp_video(pythonpath: Path, out: Path, extra: list[str]) -> dict:
    env = dict(os.environ, PYTHONPATH=str(pythonpath), MUJOCO_GL="egl")
    package = _package_dir(pythonpath, out.parent)
    if package != pythonpath / "camp_mujoco":
        raise RuntimeError(f"PYTHONPATH={pythonpath} imports camp_mujoco from {package}")
    cmd = [sys.executable, "-m", "camp_mujoco.cli", "video", "--planner", "astar", "--start",
           START, "--no-progress", "-o", str(out), *extra]
    load = os.getloadavg()[0]
    began = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=out.parent, capture_output=True, text=True)
    wall = time.perf_counter() - began
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("wrote "))
    frames = int(re.search(r": (\d+) frames", line).group(1))
    inner = float(re.search(r"in ([\d.]+) s$", line).group(1))
    return {"wall": wall, "inner": inner, "frames": frames, "bytes": out.stat().st_size,
            "load": load, "line": line}


def _baseline_tree(ref: str, into: Path) -> str:
    """Extract ``ref`` of this repository into ``into``; returns its commit hash."""
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", ref], check=True,
                            capture_output=True, text=True).stdout.strip()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", commit],
                             check=True, capture_output=True).stdout
    tar = into / "baseline.tar"
    tar.write_bytes(archive)
    with tarfile.open(tar) as t:
        t.extractall(into / "tree", filter="data")
    return commit


def _head() -> str:
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "camp_mujoco"],
                           capture_output=True, text=True).stdout.strip()
    return head + (" + uncommitted changes in camp_mujoco/" if dirty else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clip-decisions", type=int, default=4,
                    help="decisions in the encoding clip (30 frames each; default 4)")
    ap.add_argument("--rounds", type=int, default=2,
                    help="interleaved rounds of the camp video runs (default 2)")
    ap.add_argument("--baseline-ref", default="main",
                    help="git ref of the 2 fps baseline (default: main)")
    ap.add_argument("--skip-camp-video", action="store_true", help="encoding table only")
    ap.add_argument("--out", default=None, help="also write the report to this .md file")
    args = ap.parse_args()

    loads = [os.getloadavg()]
    print(f"clip: {args.clip_decisions} decisions at 10 fps, 1280x480 ...", flush=True)
    frames = _clip(args.clip_decisions)
    rows = []
    for label, suffix, encoder in WRITERS:
        r = _encode(frames, suffix, encoder)
        rows.append((label, r))
        print(f"  {label}: {r['fps']:.1f} frames/s", flush=True)
    r = _encode(frames, ".webm", "opencv", fourcc_vp8=True)
    rows.append(("OpenCV VP8 (reference; no extra)", r))
    print(f"  OpenCV VP8: {r['fps']:.1f} frames/s", flush=True)
    loads.append(os.getloadavg())

    runs: dict[str, list[dict]] = {}
    baseline_commit = None
    if not args.skip_camp_video:
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp).resolve()
            baseline_commit = _baseline_tree(args.baseline_ref, tmp)
            configs = [
                ("baseline: 2 fps (6 frames/decision), OpenCV VP9", tmp / "tree", [], ".webm"),
                ("this tree: 10 fps, PyAV VP9 real-time (defaults)", ROOT, [], ".webm"),
                ("this tree: 10 fps, PyAV H.264 (.mp4)", ROOT, [], ".mp4"),
            ]
            for rnd in range(args.rounds):
                order = configs if rnd % 2 == 0 else configs[::-1]
                for label, tree, extra, suffix in order:
                    r = _camp_video(tree, tmp / f"run{suffix}", extra)
                    runs.setdefault(label, []).append(r)
                    print(f"  round {rnd + 1} {label}: {r['wall']:.1f} s wall, "
                          f"{r['frames']} frames (load {r['load']:.1f})", flush=True)
    loads.append(os.getloadavg())
    text = report(args, frames, rows, runs, baseline_commit, loads)
    print(text, end="")
    if args.out:
        from camp_mujoco.files.atomic import atomic_write_text

        atomic_write_text(args.out, text)
        print(f"wrote {args.out}")


def report(args, frames, rows, runs, baseline_commit, loads) -> str:
    h, w = frames[0].shape[:2]
    cmd = "python benchmarks/video_encode.py"
    if args.clip_decisions != 4:
        cmd += f" --clip-decisions {args.clip_decisions}"
    if args.rounds != 2:
        cmd += f" --rounds {args.rounds}"
    if args.baseline_ref != "main":
        cmd += f" --baseline-ref {args.baseline_ref}"
    if args.out:
        cmd += f" --out {args.out}"
    fmt = ", ".join(f"{a:.2f}" for a in loads[0])
    lines = [
        "# Video: encoding speed and `camp video` wall time",
        "",
        f"Command: `MUJOCO_GL=egl {cmd}` (tree {_head()}).",
        f"Machine: {machine_line()}. Shared: other jobs were running on the 2 cores; load "
        f"average (1, 5, 15 min) {fmt} at the start, "
        + ", ".join(f"{a[0]:.2f}" for a in loads[1:]) + " (1 min) after each part. All "
        "numbers are wall time on the loaded machine; ratios measured in the same run are "
        "the meaningful part.",
        "",
        f"## Encoding one clip ({len(frames)} frames, {w}x{h}, 10 fps: "
        f"{args.clip_decisions} A* decisions from ({START}), MuJoCo follow camera | map)",
        "",
        "| writer | encoder | frames/s | ms/frame | size [MB] |",
        "|---|---|---|---|---|",
    ]
    for label, r in rows:
        lines.append(f"| {label} | `{r['name']}` | {r['fps']:.1f} | "
                     f"{1000 / r['fps']:.0f} | {r['bytes'] / 1e6:.2f} |")
    if runs:
        lines += [
            "",
            f"## `camp video --planner astar --start {START}` (to the goal), 1280x480",
            "",
            f"Baseline: `{args.baseline_ref}` = {baseline_commit[:10]} (frames_per_decision 6 "
            "= 2 fps, the camera rendered once per decision). Each run is a fresh process "
            "(wall time includes start-up and the A* plan; 'inside' is the time "
            "`write_video` reports). Rounds are interleaved, the order alternating.",
            "",
            "| configuration | frames | wall time per round [s] | median wall [s] | "
            "median inside [s] | size [MB] |",
            "|---|---|---|---|---|---|",
        ]
        for label, rs in runs.items():
            walls = [r["wall"] for r in rs]
            lines.append(f"| {label} | {rs[0]['frames']} | "
                         + " / ".join(f"{v:.1f}" for v in walls)
                         + f" | {statistics.median(walls):.1f} | "
                         f"{statistics.median(r['inner'] for r in rs):.1f} | "
                         f"{rs[0]['bytes'] / 1e6:.2f} |")
        labels = list(runs)
        base = statistics.median(r["wall"] for r in runs[labels[0]])
        new = statistics.median(r["wall"] for r in runs[labels[1]])
        ratio_frames = runs[labels[1]][0]["frames"] / runs[labels[0]][0]["frames"]
        verdict = "met" if new <= base else f"missed by {new - base:.1f} s ({new / base - 1:.0%})"
        lines += [
            "",
            f"Target (issue #17): 10 fps takes no longer than the 2 fps baseline. Median "
            f"wall time {new:.1f} s vs {base:.1f} s (ratio {new / base:.2f}) for "
            f"{ratio_frames:.1f}x the frames: {verdict}.",
        ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
