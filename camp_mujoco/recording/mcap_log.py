"""MCAP logs of a rollout that Foxglove opens (JSON messages, ``jsonschema`` schemas).

| topic | schema | when |
|---|---|---|
| ``/tf`` | ``foxglove.FrameTransform`` (map -> base_link) | start, every ``pose_stride`` ticks, decision ends |
| ``/robot/pose`` | ``foxglove.PoseInFrame`` | same times as ``/tf`` |
| ``/robot/path`` | ``foxglove.PosesInFrame`` (start + every decision-end pose so far) | start, decision ends |
| ``/map/rsrp`` | ``foxglove.Grid`` (FLOAT32 fields ``serving_rsrp_dbm``, ``rsrp_<cell>_dbm``) | t = 0 |
| ``/map/scene`` | ``foxglove.SceneUpdate`` (shelves and walls as cubes, goal, base stations) | t = 0 |
| ``/radio/measurement`` | ``camp_mujoco.RadioMeasurement`` | start, decision ends |
| ``/radio/handover`` | ``camp_mujoco.HandoverEvent`` | decision ends with a handover |
| ``/planner/decision`` | ``camp_mujoco.Decision`` | decision starts |
| ``/camera/follow`` | ``foxglove.CompressedImage`` (JPEG), optional, MuJoCo only | start, decision ends |

Log and publish times are the simulated time in integer nanoseconds (the episode starts at
0). Poses between decision ends use the env's per-tick positions with reconstructed
headings (see `camp_mujoco.recording.rollout`); decision-end poses are the env's exact ones.
Metadata record ``camp_mujoco``: scenario, env id, policy, seed, start, package version.
"""

from __future__ import annotations

import base64
import json
import math
import os
import time

import numpy as np

from camp_mujoco.files.atomic import atomic_path
from camp_mujoco.recording.foxglove_schemas import NUMERIC_TYPE_FLOAT32, schema_bytes
from camp_mujoco.recording.rollout import RecordingError, check_output, iter_rollout

__all__ = ["write_mcap", "TOPICS", "grid_message", "scene_message", "MAP_FRAME", "BASE_FRAME"]

MAP_FRAME, BASE_FRAME = "map", "base_link"

#: topic -> schema name.
TOPICS = {
    "/tf": "foxglove.FrameTransform",
    "/robot/pose": "foxglove.PoseInFrame",
    "/robot/path": "foxglove.PosesInFrame",
    "/map/rsrp": "foxglove.Grid",
    "/map/scene": "foxglove.SceneUpdate",
    "/radio/measurement": "camp_mujoco.RadioMeasurement",
    "/radio/handover": "camp_mujoco.HandoverEvent",
    "/planner/decision": "camp_mujoco.Decision",
    "/camera/follow": "foxglove.CompressedImage",
}


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))


def _stamp(t: float) -> dict:
    sec, nsec = divmod(_ns(t), 1_000_000_000)
    return {"sec": int(sec), "nsec": int(nsec)}


def _quat_yaw(yaw: float) -> dict:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}


def _pose(x: float, y: float, yaw: float, z: float = 0.0) -> dict:
    return {"position": {"x": float(x), "y": float(y), "z": float(z)},
            "orientation": _quat_yaw(float(yaw))}


def _color(r, g, b, a=1.0) -> dict:
    return {"r": float(r), "g": float(g), "b": float(b), "a": float(a)}


def grid_message(radio_map, t: float = 0.0) -> dict:
    """The RSRP map as a ``foxglove.Grid``: one FLOAT32 field for the serving RSRP and one
    per cell [dBm], row-major from the bottom-left cell, cells of the map's spacing."""
    x, y = np.asarray(radio_map.x, float), np.asarray(radio_map.y, float)
    dx = float(x[1] - x[0]) if len(x) > 1 else 1.0
    dy = float(y[1] - y[0]) if len(y) > 1 else 1.0
    layers = [np.asarray(radio_map.serving_rsrp_dbm)] + list(np.asarray(radio_map.rsrp_dbm))
    names = ["serving_rsrp_dbm"] + [f"rsrp_{n}_dbm" for n in radio_map.cell_names]
    data = np.ascontiguousarray(np.stack(layers, axis=-1).astype("<f4"))  # (ny, nx, F)
    ny, nx, nf = data.shape
    return {
        "timestamp": _stamp(t), "frame_id": MAP_FRAME,
        "pose": _pose(x[0] - dx / 2, y[0] - dy / 2, 0.0),
        "column_count": int(nx), "cell_size": {"x": dx, "y": dy},
        "row_stride": int(nx * nf * 4), "cell_stride": int(nf * 4),
        "fields": [{"name": n, "offset": 4 * i, "type": NUMERIC_TYPE_FLOAT32}
                   for i, n in enumerate(names)],
        "data": base64.b64encode(data.tobytes()).decode("ascii"),
    }


def _entity(t: float, ident: str, **primitives) -> dict:
    entity = {"timestamp": _stamp(t), "frame_id": MAP_FRAME, "id": ident,
              "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": []}
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
                 "models"):
        entity[kind] = primitives.get(kind, [])
    return entity


def scene_message(layout, base_stations=(), t: float = 0.0) -> dict:
    """Shelves and interior walls (cubes at their heights), the outer walls, the goal
    (a flat disc of the goal tolerance) and the base stations as a ``foxglove.SceneUpdate``."""
    entities = []
    colors = {"shelf": _color(0.55, 0.40, 0.25), "wall": _color(0.6, 0.6, 0.65)}
    for i, box in enumerate(layout.obstacles):
        cube = {"pose": _pose((box.xmin + box.xmax) / 2, (box.ymin + box.ymax) / 2, 0.0,
                              z=box.height / 2),
                "size": {"x": box.xmax - box.xmin, "y": box.ymax - box.ymin, "z": box.height},
                "color": colors.get(getattr(box, "kind", "shelf"), colors["shelf"])}
        entities.append(_entity(t, box.name or f"obstacle_{i}", cubes=[cube]))
    w, d, h, thick = layout.width, layout.depth, layout.wall_height, 0.2
    walls = [(w / 2, -thick / 2, w + 2 * thick, thick), (w / 2, d + thick / 2, w + 2 * thick, thick),
             (-thick / 2, d / 2, thick, d), (w + thick / 2, d / 2, thick, d)]
    entities.append(_entity(t, "outer_walls", cubes=[
        {"pose": _pose(cx, cy, 0.0, z=h / 2), "size": {"x": sx, "y": sy, "z": h},
         "color": _color(0.6, 0.6, 0.65, 0.35)} for cx, cy, sx, sy in walls]))
    goal = layout.goal
    entities.append(_entity(t, "goal", cylinders=[
        {"pose": _pose(goal.x, goal.y, 0.0, z=0.01),
         "size": {"x": 2 * goal.tolerance, "y": 2 * goal.tolerance, "z": 0.02},
         "bottom_scale": 1.0, "top_scale": 1.0, "color": _color(0.1, 0.8, 0.2, 0.6)}]))
    for bs in base_stations:
        entities.append(_entity(t, f"cell_{bs.name}", spheres=[
            {"pose": _pose(bs.x, bs.y, 0.0, z=bs.height), "size": {"x": 0.6, "y": 0.6, "z": 0.6},
             "color": _color(0.9, 0.1, 0.1)}], texts=[
            {"pose": _pose(bs.x, bs.y, 0.0, z=bs.height + 0.7), "billboard": True,
             "font_size": 14.0, "scale_invariant": True, "color": _color(1, 1, 1),
             "text": bs.name}]))
    return {"deletions": [], "entities": entities}


def _radio(step, names) -> dict:
    info = step.info
    return {"timestamp": _stamp(step.time_s), "decision": step.index,
            "cell_names": list(names), "rsrp_dbm": [float(v) for v in info["rsrp_dbm"]],
            "serving_cell": int(info["serving_cell"]),
            "serving_cell_name": str(info["serving_cell_name"]),
            "serving_rsrp_dbm": float(info["serving_rsrp_dbm"]),
            "sinr_db": float(info["sinr_db"]), "throughput_mbps": float(info["throughput_mbps"]),
            "handover": bool(info["handover"]), "handovers": int(info["handovers"]),
            "handover_count": int(info["handover_count"])}


def _xyyaw(pose) -> dict:
    return {"x": float(pose[0]), "y": float(pose[1]), "yaw": float(pose[2])}


class _Log:
    def __init__(self, writer):
        self.writer = writer
        self.channels: dict[str, int] = {}
        schemas: dict[str, int] = {}
        for topic, name in TOPICS.items():
            if name not in schemas:
                schemas[name] = writer.register_schema(name=name, encoding="jsonschema",
                                                       data=schema_bytes(name))
            self.channels[topic] = writer.register_channel(topic=topic, message_encoding="json",
                                                           schema_id=schemas[name])
        self.counts = {topic: 0 for topic in TOPICS}

    def add(self, topic: str, t: float, message: dict) -> None:
        ns = _ns(t)
        self.writer.add_message(self.channels[topic], log_time=ns, publish_time=ns,
                                data=json.dumps(message, separators=(",", ":"),
                                                allow_nan=False).encode())
        self.counts[topic] += 1

    def pose(self, t: float, x: float, y: float, yaw: float) -> None:
        pose = _pose(x, y, yaw)
        self.add("/tf", t, {"timestamp": _stamp(t), "parent_frame_id": MAP_FRAME,
                            "child_frame_id": BASE_FRAME,
                            "translation": pose["position"], "rotation": pose["orientation"]})
        self.add("/robot/pose", t, {"timestamp": _stamp(t), "frame_id": MAP_FRAME, "pose": pose})


def _jpeg(frame: np.ndarray, quality: int = 85) -> str:
    import cv2

    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:  # pragma: no cover
        raise RuntimeError("JPEG encoding failed")
    return base64.b64encode(buf.tobytes()).decode("ascii")


def write_mcap(path: str | os.PathLike, env, policy, *, policy_name: str = "policy",
               seed: int | None = None, start=None, max_decisions: int | None = None,
               pose_stride: int = 5, camera: bool = False, camera_size: tuple[int, int] = (320, 240),
               progress: bool | None = None) -> dict:
    """Roll ``policy`` out in ``env`` and write an MCAP log of it to ``path`` (atomically).

    Args:
        path: output file, must end in ``.mcap``.
        env: a CampNav env (``gymnasium.make`` of either id).
        policy: ``obs -> action``.
        policy_name: what drives (``astar``, ``oracle``, ``checkpoint:<path>``), stored in the
            metadata and in every ``/planner/decision``.
        seed, start, max_decisions: as `iter_rollout`.
        pose_stride: log ``/tf`` and ``/robot/pose`` every this many control ticks (5 = 10 Hz).
        camera: also log the MuJoCo follow camera at the start and every decision end as JPEG
            ``/camera/follow`` (MuJoCo env only).
        camera_size: (width, height) of those images [px].
        progress: tqdm bar (None: only on a terminal).

    Returns a summary: ``decisions``, ``messages`` per topic, ``bytes``, ``seconds``,
    ``sim_time_s``. Raises `RecordingError` on bad input, before rolling out.
    """
    import mcap
    from mcap.writer import CompressionType, Writer
    from tqdm import tqdm

    from camp_mujoco._version import __version__

    path = check_output(path, (".mcap",), "MCAP")
    if isinstance(pose_stride, bool) or not isinstance(pose_stride, int) or pose_stride < 1:
        raise RecordingError(f"pose_stride must be an int >= 1, got {pose_stride!r}")
    u = env.unwrapped
    if camera and getattr(u, "backend_name", None) != "mujoco":
        raise RecordingError("camera frames need the MuJoCo env (backend 'mujoco')")
    began = time.perf_counter()
    names = list(u.radio_map.cell_names)
    total = max_decisions
    steps = iter_rollout(env, policy, seed=seed, start=start, max_decisions=max_decisions)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        writer = Writer(f, compression=CompressionType.ZSTD)
        writer.start(profile="", library=f"camp-mujoco {__version__} (mcap {mcap.__version__})")
        log = _Log(writer)
        first = next(steps)
        writer.add_metadata("camp_mujoco", {
            "scenario": str(u.scenario.name), "env_id": str(env.spec.id if env.spec else ""),
            "backend": str(u.backend_name), "agent": policy_name,
            "seed": "" if seed is None else str(seed),
            "start": ",".join(f"{v:.6g}" for v in first.pose),
            "max_decisions": "" if max_decisions is None else str(max_decisions),
            "package_version": __version__, "time": "simulated, ns since reset"})
        log.add("/map/rsrp", 0.0, grid_message(u.radio_map, 0.0))
        log.add("/map/scene", 0.0, scene_message(u.layout, u.scenario.base_stations, 0.0))
        path_poses = [_pose(*first.pose)]

        def end_of(step):
            t = step.time_s
            log.add("/robot/path", t, {"timestamp": _stamp(t), "frame_id": MAP_FRAME,
                                       "poses": list(path_poses)})
            log.add("/radio/measurement", t, _radio(step, names))
            if camera:
                frame = u.backend.render("follow", width=camera_size[0], height=camera_size[1])
                log.add("/camera/follow", t, {"timestamp": _stamp(t), "frame_id": "follow_camera",
                                              "data": _jpeg(np.ascontiguousarray(frame)),
                                              "format": "jpeg"})

        log.pose(first.time_s, *first.pose)
        end_of(first)
        previous = first
        bar = tqdm(total=total, unit="decision", desc=f"record {path.name}", disable=None if progress is None else not progress, leave=False)
        decisions = 0
        for step in steps:
            decisions += 1
            t0 = previous.time_s
            info = step.info
            log.add("/planner/decision", t0, {
                "timestamp": _stamp(t0), "index": step.index, "policy": policy_name,
                "action": int(step.action), "heading_deg": 45.0 * step.action,
                "pose_before": _xyyaw(step.pose_before), "pose_after": _xyyaw(step.pose),
                "duration_s": step.time_s - t0, "reward": step.reward,
                "reward_delay": float(info.get("reward_delay", 0.0)),
                "reward_signal": float(info.get("reward_signal", 0.0)),
                "reward_handover": float(info.get("reward_handover", 0.0)),
                "return": step.return_, "goal_distance_m": float(info["goal_distance_m"]),
                "collided": bool(info["collided"]), "reached_goal": bool(info["is_success"]),
                "truncated": step.truncated})
            for k in range(pose_stride - 1, len(step.times) - 1, pose_stride):
                log.pose(step.times[k], *step.positions[k], step.yaws[k])
            log.pose(step.time_s, *step.pose)
            path_poses.append(_pose(*step.pose))
            if info["handovers"]:
                log.add("/radio/handover", step.time_s, {
                    "timestamp": _stamp(step.time_s), "decision": step.index,
                    "from_cell": str(previous.info["serving_cell_name"]),
                    "to_cell": str(info["serving_cell_name"]), "handovers": int(info["handovers"]),
                    "handover_count": int(info["handover_count"])})
            end_of(step)
            previous = step
            bar.update(1)
        bar.close()
        writer.finish()
    return {"path": str(path), "decisions": decisions, "messages": dict(log.counts),
            "bytes": path.stat().st_size, "seconds": time.perf_counter() - began,
            "sim_time_s": previous.time_s, "success": bool(previous.info["is_success"])}
