"""CLI smoke tests: ``camp train`` at a tiny budget, ``camp eval`` on its checkpoint."""

import json

import pytest

from camp_mujoco.cli import build_parser, main


def test_train_then_eval(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--config", "grid", "--out", str(out),
            "--set", "training.episodes=2", "--set", "training.eval_every=1",
            "--set", "training.eval_starts=2", "--set", "quantizer.params.bins=[4,4]"]
    assert main(args) == 0
    for name in ("agent.npz", "checkpoint.npz", "curve.csv", "final_eval.json", "config.json"):
        assert (out / name).is_file()
    assert json.loads((out / "config.json").read_text())["quantizer"]["params"]["bins"] == [4, 4]
    assert main(args) == 0  # resumes: already complete, re-writes the final artefacts
    report = tmp_path / "eval.json"
    assert main(["eval", "--checkpoint", str(out / "agent.npz"), "--starts", "3", "--seed", "1",
                 "--out", str(report)]) == 0
    doc = json.loads(report.read_text())
    assert doc["env_id"] == "camp_mujoco/CampNav-v0" and len(doc["per_start"]) == 3
    assert "success_rate" in capsys.readouterr().out


def test_user_errors_exit_2(tmp_path, capsys):
    assert main(["train", "--set", "training.episodez=2", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "training.episodez" in err
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"garbage")
    assert main(["eval", "--checkpoint", str(bad)]) == 2
    assert str(bad) in capsys.readouterr().err
    assert main(["eval", "--checkpoint", str(tmp_path / "missing.npz")]) == 2
    assert main(["train", "--config", str(tmp_path / "nope.toml")]) == 2


@pytest.mark.parametrize("command, options", [
    ("train", ["--config", "--set", "--out", "--no-resume"]),
    ("eval", ["--checkpoint", "--env-id", "--starts", "--seed", "--out"]),
])
def test_help_documents_every_option(command, options, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([command, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for option in options:
        assert option in text
