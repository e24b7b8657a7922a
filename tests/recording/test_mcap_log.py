"""MCAP logs: read back with mcap's reader, decode, validate against the stored schemas."""

import base64
import json
import math

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from camp_mujoco.recording.foxglove_schemas import SCHEMAS
from camp_mujoco.recording.mcap_log import TOPICS, write_mcap
from camp_mujoco.recording.rollout import RecordingError, make_policy

N_DECISIONS = 4
START = (5.0, 5.0, 0.3)


def _read(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [(schema, channel, message, json.loads(message.data))
                    for schema, channel, message in reader.iter_messages(log_time_order=True)]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return summary, messages, metadata


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    spec = make_policy(planner="astar", backend="kinematic")
    infos = []

    def policy(obs):  # record what the env reported, to compare with the log
        infos.append(dict(spec.env.unwrapped._get_info(0, None)))
        return spec.policy(obs)

    path = tmp_path_factory.mktemp("mcap") / "run.mcap"
    out = write_mcap(path, spec.env, policy, policy_name="astar", seed=3, start=START,
                     max_decisions=N_DECISIONS, progress=False)
    final_pose = spec.env.unwrapped.backend.pose
    radio_map = spec.env.unwrapped.radio_map
    spec.env.close()
    return path, out, infos, final_pose, radio_map


def test_topics_counts_and_schema_names(recorded):
    path, out, _, _, _ = recorded
    summary, messages, _ = _read(path)
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == set(TOPICS)
    for topic, channel in channels.items():
        schema = summary.schemas[channel.schema_id]
        assert schema.name == TOPICS[topic]
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
    counts = {c.topic: summary.statistics.channel_message_counts.get(cid, 0)
              for cid, c in summary.channels.items()}
    per_decision = len(range(4, 149, 5)) + 1  # every 5th tick + the exact end pose
    assert counts["/tf"] == counts["/robot/pose"] == 1 + N_DECISIONS * per_decision
    assert counts["/map/rsrp"] == counts["/map/scene"] == 1
    assert counts["/planner/decision"] == N_DECISIONS
    assert counts["/radio/measurement"] == counts["/robot/path"] == N_DECISIONS + 1
    assert counts["/camera/follow"] == 0
    assert counts == out["messages"]
    assert out["bytes"] == path.stat().st_size
    names = {s.name for s in summary.schemas.values()}
    assert {"foxglove.FrameTransform", "foxglove.PoseInFrame", "foxglove.PosesInFrame",
            "foxglove.Grid", "foxglove.SceneUpdate", "foxglove.CompressedImage"} <= names


def test_every_message_validates_against_its_schema(recorded):
    path = recorded[0]
    _, messages, _ = _read(path)
    validators = {}
    for schema, _, _, doc in messages:
        if schema.name not in validators:
            stored = json.loads(schema.data)
            assert {k: v for k, v in stored.items() if k != "$schema"} == SCHEMAS[schema.name]
            validators[schema.name] = jsonschema.Draft202012Validator(stored)
        validators[schema.name].validate(doc)
    assert len(validators) == len(set(TOPICS.values())) - 1  # no camera, no handover schema
    # a broken message fails: the schemas are not vacuous
    bad = {"timestamp": {"sec": 0, "nsec": 0}, "frame_id": "map", "pose": {"position": {}}}
    with pytest.raises(jsonschema.ValidationError):
        validators["foxglove.PoseInFrame"].validate(bad)


def test_pose_and_times_decode_to_what_was_logged(recorded):
    path, out, infos, final_pose, _ = recorded
    _, messages, _ = _read(path)
    poses = [(m, d) for s, c, m, d in messages if c.topic == "/robot/pose"]
    first_msg, first = poses[0]
    assert first_msg.log_time == 0
    x0, y0, yaw0 = infos[0]["pose"]  # the env's start pose (yaw as the backend keeps it)
    assert (x0, y0, yaw0) == pytest.approx(START)
    assert first["pose"]["position"] == {"x": x0, "y": y0, "z": 0.0}
    assert first["pose"]["orientation"]["z"] == math.sin(yaw0 / 2)
    last_msg, last = poses[-1]
    x, y, yaw = final_pose
    assert last["pose"]["position"] == {"x": x, "y": y, "z": 0.0}
    assert last["pose"]["orientation"] == {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2),
                                           "w": math.cos(yaw / 2)}
    assert last_msg.log_time == last_msg.publish_time == N_DECISIONS * 3_000_000_000
    assert last["timestamp"] == {"sec": 3 * N_DECISIONS, "nsec": 0}
    times = [m.log_time for _, _, m, _ in messages]
    assert times == sorted(times)
    decisions = [d for s, c, m, d in messages if c.topic == "/planner/decision"]
    # each decision's start pose is the pose the policy saw
    for d, info in zip(decisions, infos):
        assert (d["pose_before"]["x"], d["pose_before"]["y"]) == info["pose"][:2]
    tf = [d for s, c, m, d in messages if c.topic == "/tf"][-1]
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("map", "base_link")
    assert tf["translation"] == last["pose"]["position"]
    radio = [d for s, c, m, d in messages if c.topic == "/radio/measurement"]
    assert radio[0]["rsrp_dbm"] == list(infos[0]["rsrp_dbm"])
    assert radio[0]["serving_cell_name"] == infos[0]["serving_cell_name"]


def test_grid_decodes_exactly(recorded):
    path, _, _, _, radio_map = recorded
    _, messages, _ = _read(path)
    (grid,) = [d for s, c, m, d in messages if c.topic == "/map/rsrp"]
    ny, nx = radio_map.serving_rsrp_dbm.shape
    n_fields = 1 + radio_map.n_cells
    assert grid["column_count"] == nx
    assert grid["cell_stride"] == 4 * n_fields and grid["row_stride"] == 4 * n_fields * nx
    assert all(f["type"] == 7 for f in grid["fields"])
    data = np.frombuffer(base64.b64decode(grid["data"]), dtype="<f4").reshape(ny, nx, n_fields)
    np.testing.assert_array_equal(data[..., 0], radio_map.serving_rsrp_dbm.astype(np.float32))
    for c in range(radio_map.n_cells):
        offset = grid["fields"][1 + c]["offset"] // 4
        np.testing.assert_array_equal(data[..., offset], radio_map.rsrp_dbm[c].astype(np.float32))
    # the corner sits half a cell below-left of the first cell centre
    dx = grid["cell_size"]["x"]
    assert grid["pose"]["position"]["x"] == pytest.approx(radio_map.x[0] - dx / 2)
    assert grid["pose"]["position"]["y"] == pytest.approx(radio_map.y[0] - grid["cell_size"]["y"] / 2)


def test_scene_and_metadata(recorded):
    path = recorded[0]
    _, messages, metadata = _read(path)
    (scene,) = [d for s, c, m, d in messages if c.topic == "/map/scene"]
    ids = {e["id"] for e in scene["entities"]}
    assert {"outer_walls", "goal"} <= ids
    assert sum(len(e["cubes"]) for e in scene["entities"]) >= 4 + 1  # walls + shelves
    meta = metadata["camp_mujoco"]
    import camp_mujoco

    assert meta["agent"] == "astar" and meta["seed"] == "3" and meta["scenario"]
    assert meta["package_version"] == camp_mujoco.__version__


def _leftovers(directory):
    return sorted(p.name for p in directory.iterdir())


def test_bad_output_paths_fail_before_writing(tmp_path):
    spec = make_policy(planner="astar", backend="kinematic")
    with pytest.raises(RecordingError, match="extension"):
        write_mcap(tmp_path / "run.json", spec.env, spec.policy)
    with pytest.raises(RecordingError, match="does not exist"):
        write_mcap(tmp_path / "missing" / "run.mcap", spec.env, spec.policy)
    (tmp_path / "adir.mcap").mkdir()
    with pytest.raises(RecordingError, match="directory"):
        write_mcap(tmp_path / "adir.mcap", spec.env, spec.policy)
    with pytest.raises(RecordingError, match="MuJoCo"):
        write_mcap(tmp_path / "run.mcap", spec.env, spec.policy, camera=True)
    assert _leftovers(tmp_path) == ["adir.mcap"]
    spec.env.close()


def test_error_during_rollout_leaves_no_file(tmp_path):
    spec = make_policy(planner="astar", backend="kinematic")
    calls = []

    def failing(obs):
        calls.append(obs)
        if len(calls) == 2:
            raise RuntimeError("policy broke")
        return spec.policy(obs)

    with pytest.raises(RuntimeError, match="policy broke"):
        write_mcap(tmp_path / "run.mcap", spec.env, failing, max_decisions=5, progress=False)
    assert _leftovers(tmp_path) == []
    spec.env.close()


def test_policy_choice_errors():
    with pytest.raises(RecordingError, match="exactly one"):
        make_policy()
    with pytest.raises(RecordingError, match="planner"):
        make_policy(planner="dijkstra")
    from camp_mujoco.agents import CheckpointError

    with pytest.raises(CheckpointError, match="no such checkpoint"):
        make_policy(checkpoint="/nonexistent/agent.npz")
