"""``camp video`` and ``camp record``: argument definitions and implementations.

``cli.build_parser`` registers them with `add_video_parser` / `add_record_parser`. Bad
input raises `RecordingError` / ``CheckpointError`` (ValueErrors of camp_mujoco) that
``cli.main`` prints as one line with exit status 2; both check the output path before
rolling out, and no partial file is left on any error.
"""

from __future__ import annotations

import argparse

from camp_mujoco.cli.types import int_at_least
from camp_mujoco.cli.types import positive_float as _positive_float

__all__ = ["add_video_parser", "add_record_parser", "cmd_video", "cmd_record"]


def _add_policy_args(p: argparse.ArgumentParser) -> None:
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--checkpoint", metavar="PATH",
                     help="HybridQAgent checkpoint of camp train (agent.npz or checkpoint.npz); "
                          "its env arguments are reused")
    who.add_argument("--planner", choices=("astar", "oracle"),
                     help="map-aware planner instead of an agent (oracle: ~20 s to solve)")
    p.add_argument("--scenario", default=None, metavar="NAME|PATH",
                   help="scenario (default: the checkpoint's, else 'default')")
    p.add_argument("--seed", type=int_at_least(0), default=0,
                   help="reset seed, >= 0 (default: %(default)s)")
    p.add_argument("--start", default=None, metavar="X,Y[,YAW]",
                   help="start pose [m, m, rad] (default: random from --seed)")
    p.add_argument("--max-decisions", type=int_at_least(1), default=None, metavar="N",
                   help="stop after N decisions (default: until the episode ends)")
    p.add_argument("--no-progress", dest="progress", action="store_false", default=None,
                   help="no progress bar")


def add_video_parser(commands) -> argparse.ArgumentParser:
    p = commands.add_parser(
        "video", help="write a video of a rollout (MuJoCo camera | map, HUD)",
        description="Roll out an agent or planner in the MuJoCo env and write a video: the "
                    "follow (or top-down) camera and the map side by side with a HUD (time, "
                    "RSRP, serving cell, handovers, reward). Frames are rendered inside every "
                    "decision from the live physics, --fps per simulated second, and play "
                    "at --speed times simulated time. .webm is VP9 (default), .mp4 is H.264; "
                    "with the 'video' extra (PyAV) both use fast encoder settings, without it "
                    ".webm falls back to OpenCV's slow VP9.")
    _add_policy_args(p)
    p.add_argument("-o", "--output", default="rollout.webm", metavar="FILE",
                   help="FILE.webm or FILE.mp4 (default: %(default)s)")
    p.add_argument("--fps", type=_positive_float, default=None, metavar="F",
                   help="frames per simulated second, 50/k for the 50 Hz control ticks "
                        "(50, 25, 16.67, 12.5, 10, ...; default: 10)")
    p.add_argument("--speed", type=_positive_float, default=1.0, metavar="X",
                   help="playback speed-up: the video plays at F x X frames/s (1: real time, "
                        "4: a 4x time-lapse; default: %(default)s)")
    p.add_argument("--frames-per-decision", type=int_at_least(1), default=None, metavar="N",
                   help="deprecated alias of --fps N/3 (frames per 3 s decision)")
    p.add_argument("--camera", choices=("follow", "top_down"), default="follow",
                   help="MuJoCo camera of the left panel (default: %(default)s)")
    p.add_argument("--encoder", choices=("auto", "pyav", "opencv", "opencv-vp8"),
                   default="auto",
                   help="auto: PyAV if installed, else OpenCV VP9 (.webm only); opencv-vp8: "
                        "OpenCV's VP8, faster than its VP9 (default: %(default)s)")
    p.add_argument("--size", default="1280x480", metavar="WxH",
                   help="frame size in pixels (default: %(default)s)")
    p.add_argument("--still", default=None, metavar="FILE.png",
                   help="also write the last frame as a PNG")
    p.set_defaults(func=cmd_video)
    return p


def add_record_parser(commands) -> argparse.ArgumentParser:
    p = commands.add_parser(
        "record", help="write an MCAP log of a rollout (opens in Foxglove)",
        description="Roll out an agent or planner and write an MCAP file with Foxglove JSON "
                    "schemas: /tf, /robot/pose, /robot/path, /map/rsrp (Grid), /map/scene "
                    "(SceneUpdate), /radio/measurement, /radio/handover, /planner/decision and "
                    "optionally /camera/follow (JPEG). Times are simulated time.")
    _add_policy_args(p)
    p.add_argument("-o", "--output", default="rollout.mcap", metavar="FILE.mcap",
                   help="output file (default: %(default)s)")
    p.add_argument("--backend", choices=("mujoco", "kinematic"), default="mujoco",
                   help="simulator (default: %(default)s)")
    p.add_argument("--camera", action="store_true",
                   help="log the follow camera at every decision end (MuJoCo only)")
    p.set_defaults(func=cmd_record)
    return p


def _size(text: str) -> tuple[int, int]:
    from camp_mujoco.recording.rollout import RecordingError

    from camp_mujoco.recording.video import check_video_size

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise RecordingError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1280x480") from None
    check_video_size(w, h)
    return w, h


def cmd_video(args) -> int:
    import sys
    import warnings

    from camp_mujoco.recording.rollout import RecordingError, check_output, make_policy
    from camp_mujoco.recording.video import VIDEO_SUFFIXES, resolve_encoder, write_video

    # check the output and the options before loading a checkpoint or solving a planner
    resolve_encoder(check_output(args.output, VIDEO_SUFFIXES, "video"), args.encoder)
    size = _size(args.size)
    if args.frames_per_decision is not None:
        if args.fps is not None:
            raise RecordingError("give --fps or the deprecated --frames-per-decision, not both")
        print("camp video: --frames-per-decision is deprecated; use --fps (frames per "
              "simulated second)", file=sys.stderr)
    spec = make_policy(checkpoint=args.checkpoint, planner=args.planner,
                       scenario=args.scenario, backend="mujoco")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # said once above
            out = write_video(args.output, spec.env, spec.policy, seed=args.seed,
                              start=args.start, max_decisions=args.max_decisions,
                              fps=args.fps, speed=args.speed,
                              frames_per_decision=args.frames_per_decision, size=size,
                              camera=args.camera, encoder=args.encoder,
                              progress=args.progress, still=args.still)
    finally:
        spec.env.close()
    print(f"wrote {out['path']}: {out['frames']} frames {out['size'][0]}x{out['size'][1]}, "
          f"{out['fps']:.4g} per simulated second played at {out['playback_fps']:.4g} fps "
          f"({out['speed']:g}x), {out['encoder']} ({out['decisions']} decisions, "
          f"{out['sim_time_s']:.1f} s simulated), {out['bytes'] / 1e6:.2f} MB in "
          f"{out['seconds']:.1f} s")
    if out["encoder"].startswith("opencv"):
        print("  note: OpenCV's VP9 uses libvpx's slow default settings; pip install "
              "'camp-mujoco[video]' (PyAV) for real-time VP9 and H.264", file=sys.stderr)
    return 0


def cmd_record(args) -> int:
    from camp_mujoco.recording.mcap_log import write_mcap
    from camp_mujoco.recording.rollout import check_output, make_policy

    check_output(args.output, (".mcap",), "MCAP")
    spec = make_policy(checkpoint=args.checkpoint, planner=args.planner,
                       scenario=args.scenario, backend=args.backend)
    try:
        out = write_mcap(args.output, spec.env, spec.policy, policy_name=spec.name,
                         seed=args.seed, start=args.start, max_decisions=args.max_decisions,
                         camera=args.camera, progress=args.progress)
    finally:
        spec.env.close()
    counts = ", ".join(f"{t} {n}" for t, n in out["messages"].items() if n)
    print(f"wrote {out['path']}: {out['decisions']} decisions, {out['sim_time_s']:.1f} s "
          f"simulated, {out['bytes'] / 1e6:.2f} MB in {out['seconds']:.1f} s")
    print(f"  messages: {counts}")
    return 0
