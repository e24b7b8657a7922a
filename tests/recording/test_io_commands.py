"""``camp record`` / ``camp video`` end to end, and their one-line input errors."""

import pytest
from mcap.reader import make_reader

from camp_mujoco.cli import main


def test_camp_record_kinematic(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    assert main(["record", "--planner", "astar", "--backend", "kinematic", "--start", "5,5,0",
                 "--max-decisions", "2", "--no-progress", "-o", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count > 0


def test_camp_video_and_record_camera(tmp_path, capsys):
    video, log = tmp_path / "run.webm", tmp_path / "cam.mcap"
    assert main(["video", "--planner", "astar", "--start", "5,5,0", "--max-decisions", "1",
                 "--fps", "1", "--size", "256x128", "--no-progress",
                 "-o", str(video)]) == 0
    assert "3 frames 256x128" in capsys.readouterr().out
    assert main(["record", "--planner", "astar", "--camera", "--start", "5,5,0",
                 "--max-decisions", "1", "--no-progress", "-o", str(log)]) == 0
    with open(log, "rb") as f:
        reader = make_reader(f)
        images = list(reader.iter_messages(topics=["/camera/follow"]))
    assert len(images) == 2 and images[0][0].name == "foxglove.CompressedImage"


@pytest.mark.parametrize("argv, message", [
    (["video", "--planner", "astar", "-o", "{tmp}/x.gif"], "unknown video extension"),
    (["record", "--planner", "astar", "-o", "{tmp}/x.bag"], "unknown MCAP extension"),
    (["record", "--planner", "astar", "-o", "{tmp}/no/x.mcap"], "does not exist"),
    (["record", "--checkpoint", "{tmp}/missing.npz", "-o", "{tmp}/x.mcap"], "no such checkpoint"),
    (["video", "--checkpoint", "{tmp}/missing.npz", "-o", "{tmp}/x.webm"], "no such checkpoint"),
    (["record", "--planner", "astar", "--start", "5;5", "-o", "{tmp}/x.mcap"], "--start"),
])
def test_input_errors_are_one_line_exit_2(tmp_path, capsys, argv, message):
    argv = [a.format(tmp=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("camp: error:") and message in err and "\n" not in err
    assert list(tmp_path.iterdir()) == []


def test_trained_checkpoint_records_and_films(tmp_path):
    """The whole chain a user runs: camp train, then camp record and camp video from its
    checkpoint."""
    from mcap.reader import make_reader

    from camp_mujoco.cli import main

    run = tmp_path / "run"
    assert main(["train", "--config", "grid", "--out", str(run), "--set", "training.episodes=2",
                 "--set", "training.eval_every=2", "--set", "training.eval_starts=1",
                 "--set", "training.checkpoint_every=2"]) == 0
    mcap_path = tmp_path / "agent.mcap"
    assert main(["record", "--checkpoint", str(run / "agent.npz"), "--backend", "kinematic",
                 "--max-decisions", "3", "--no-progress", "-o", str(mcap_path)]) == 0
    with open(mcap_path, "rb") as f:
        summary = make_reader(f).get_summary()
    counts = {summary.channels[c].topic: n
              for c, n in summary.statistics.channel_message_counts.items()}
    assert counts["/planner/decision"] == 3
    video_path = tmp_path / "agent.webm"
    assert main(["video", "--checkpoint", str(run / "agent.npz"), "--max-decisions", "1",
                 "--frames-per-decision", "2", "--size", "320x160", "--no-progress",
                 "-o", str(video_path)]) == 0
    assert video_path.stat().st_size > 1000
