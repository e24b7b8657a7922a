"""``camp run --quick`` end to end: the report agrees with the stored run records."""

import csv
import json
import math
import subprocess
import sys

import cv2
import numpy as np
import pytest

from camp_mujoco.agents import HybridQAgent
from camp_mujoco.experiments.metrics import iqm
from camp_mujoco.cli.run import QUICK, VIDEO, VIDEO_FILE, VIDEO_STILL

LABELS = ["value-aware Q-ODA", "Q-ODA", "grid Q-learning", "A*", "oracle"]


def _same(a, b):
    """Equal, with None / NaN (a failed episode's path ratio) counted as equal."""
    def norm(v):
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else v
    if isinstance(a, float) or isinstance(b, float):
        a, b = norm(a), norm(b)
        return a == b or (a is not None and b is not None and a == pytest.approx(b, abs=1e-9))
    return a == b


def _camp(*args):
    return subprocess.run([sys.executable, "-m", "camp_mujoco", *args], capture_output=True,
                          text=True, timeout=900)


@pytest.mark.slow  # 15-35 s on 2 cores (load-dependent); the oracle solve is most of it
def test_camp_run_quick_report_matches_records(tmp_path):
    out = tmp_path / "results"
    run = _camp("run", "--quick", "--out", str(out), "--no-progress")
    assert run.returncode == 0, run.stderr
    doc = json.loads((out / "report.json").read_text())
    md = (out / "report.md").read_text()
    assert doc["scenario"] == "thesis" and doc["quick"] is True
    assert [r["method"] for r in doc["rows"]] == LABELS
    assert len(doc["computed"]) == 5 and doc["reused"] == []

    # every method on the same fixed starts
    records = {label: json.loads((out / "runs" / f"{key}.json").read_text())
               for label, key in doc["runs"].items()}
    starts = doc["eval_starts"]
    assert len(starts) == QUICK["eval_starts"]
    for record in records.values():
        assert [p["start"] for p in record["per_start"]] == starts

    # the table is the records' numbers
    oracle_iqm = iqm(np.array([p["full_return"] for p in records["oracle"]["per_start"]]))
    assert oracle_iqm > 0
    for row in doc["rows"]:
        per_start = records[row["method"]]["per_start"]
        returns = np.array([p["full_return"] for p in per_start])
        assert row["mean_full_return"] == pytest.approx(returns.mean())
        assert row["iqm_full_return"] == pytest.approx(iqm(returns))
        assert row["iqm_ci_low"] <= row["iqm_full_return"] <= row["iqm_ci_high"]
        assert row["success_rate"] == pytest.approx(np.mean([p["success"] for p in per_start]))
        assert row["fraction_of_oracle"] == pytest.approx(iqm(returns) / oracle_iqm)
        assert row["mean_handovers"] == pytest.approx(np.mean([p["handovers"] for p in per_start]))
        assert row["mean_rsrp_dbm"] == pytest.approx(np.mean([p["mean_rsrp_dbm"] for p in per_start]))
        assert row["mean_time_below_poor_s"] == pytest.approx(
            np.mean([p["time_below_poor_s"] for p in per_start]))
        ratios = [p["relative_path_length"] for p in per_start if p["success"]]
        assert _same(row["path_length_ratio"], float(np.mean(ratios)) if ratios else None)
        line = next(li for li in md.splitlines() if li.startswith(f"| {row['method']} |"))
        assert f"| {row['mean_full_return']:.1f} |" in line
        assert f"| {row['success_rate']:.2f} |" in line
    rows = {r["method"]: r for r in doc["rows"]}
    assert rows["oracle"]["fraction_of_oracle"] == pytest.approx(1.0)
    assert rows["A*"]["success_rate"] == 1.0 and rows["oracle"]["success_rate"] == 1.0
    assert rows["A*"]["K"] is None and rows["grid Q-learning"]["K"] == 121
    agent = HybridQAgent.load(out / "work" / doc["runs"]["value-aware Q-ODA"] / "agent.npz")
    assert rows["value-aware Q-ODA"]["K"] == agent.quantizer.K == records["value-aware Q-ODA"]["K"]
    assert rows["value-aware Q-ODA"]["episodes"] == QUICK["episodes"] == agent.episodes

    # the resolved configs
    oda = json.loads((out / "configs" / "oda.json").read_text())
    grid = json.loads((out / "configs" / "grid.json").read_text())
    assert oda["quantizer"]["name"] == "oda" and grid["quantizer"]["name"] == "grid"
    assert oda["training"]["episodes"] == grid["training"]["episodes"] == QUICK["episodes"]
    assert oda["env"]["scenario"] == "thesis" and oda["env"]["id"] == "camp_mujoco/CampNav-v0"

    # the kinematic rollout is the value-aware Q-ODA evaluation from the first start; MuJoCo was capped
    backends = doc["rollout_backends"]
    kinematic = backends["kinematic"]["metrics"]
    first = records["value-aware Q-ODA"]["per_start"][0]
    for key, value in kinematic.items():
        assert _same(value, first[key]), key
    assert backends["mujoco"]["env_id"] == "camp_mujoco/CampNavMujoco-v0"
    assert backends["mujoco"]["metrics"]["decisions"] <= QUICK["mujoco_decisions"]
    with open(out / "trajectories.csv") as f:
        table = list(csv.DictReader(f))
    for name, backend in backends.items():
        mine = [r for r in table if r["backend"] == name]
        assert len(mine) == backend["metrics"]["decisions"] + 1
        assert [float(mine[0]["x_m"]), float(mine[0]["y_m"])] == pytest.approx(starts[0][:2])
        assert [float(mine[-1]["x_m"]), float(mine[-1]["y_m"])] == pytest.approx(
            backend["end_pose"][:2])
        total = sum(float(r["full_reward"]) for r in mine)
        assert total == pytest.approx(backend["metrics"]["full_return"])
    compare = doc["rollout"]["compare"]
    end_k, end_m = backends["kinematic"]["end_pose"], backends["mujoco"]["end_pose"]
    assert compare["end_distance_m"] == pytest.approx(math.dist(end_k[:2], end_m[:2]))
    assert compare["max_deviation_m"] < 0.5  # the backends agree decision by decision
    assert "## value-aware Q-ODA in MuJoCo" in md and f"{compare['end_distance_m']:.2f} m" in md
    rollout = json.loads((out / "rollout.json").read_text())
    assert rollout["backends"]["mujoco"]["end_pose"] == pytest.approx(end_m)

    for name in ("trajectories.png", "oda_codebook.png", "curves.png"):
        assert (out / name).stat().st_size > 5000 and f"]({name})" in md
        assert cv2.imread(str(out / name)).shape[0] > 200  # a real PNG
    # the video of the MuJoCo rollout: the capped episode, every frame decodable
    clip = doc["video"]
    assert clip["file"] == VIDEO_FILE and clip["decisions"] == QUICK["mujoco_decisions"]
    assert clip["frames"] == math.floor(clip["sim_time_s"] * VIDEO["fps"] + 1e-9)
    reader = cv2.VideoCapture(str(out / VIDEO_FILE))
    frames = []
    while True:
        ok, frame = reader.read()
        if not ok:
            break
        frames.append(frame)
    reader.release()
    assert len(frames) == clip["frames"] and frames[0].shape == (300, 800, 3)
    still = cv2.imread(str(out / VIDEO_STILL))
    assert still.shape == (300, 800, 3) and f"]({VIDEO_FILE})" in md and f"]({VIDEO_STILL})" in md
    assert doc["wall_s"]["total"] > 0 and "Wall time:" in md

    # a second call resumes: nothing is trained again
    again = _camp("run", "--quick", "--out", str(out), "--no-progress", "--no-mujoco",
                  "--no-figures")
    assert again.returncode == 0, again.stderr
    assert "0 runs computed, 5 reused" in again.stdout
    doc2 = json.loads((out / "report.json").read_text())
    assert doc2["rows"] == doc["rows"] and "mujoco" not in doc2["rollout_backends"]
    assert "MuJoCo run skipped" in (out / "report.md").read_text()
    assert doc2["video"] is None and "No video" in (out / "report.md").read_text()
