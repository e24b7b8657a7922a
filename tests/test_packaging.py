"""The wheel carries models/ and data/ and works outside the checkout."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps",
                    "--no-build-isolation", "-w", str(out), "-q"], check=True)
    (path,) = out.glob("camp_mujoco-*.whl")
    return path


def test_wheel_contains_models_and_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    for scenario in ("thesis", "open_hall", "dense_aisles", "long_hall", "dead_zone",
                     "three_cell"):
        assert f"camp_mujoco/data/{scenario}.toml" in names
        assert f"camp_mujoco/data/{scenario}.radio.npz" in names
    assert any(n.startswith("camp_mujoco/models/husky/") for n in names)
    assert "camp_mujoco/cli/__init__.py" in names


@pytest.mark.slow
def test_installed_wheel_loads_default_scenario_from_elsewhere(wheel, tmp_path):
    """The wheel alone, installed with ``pip install --target`` and imported by this very
    interpreter: the dependencies come from wherever the test runs (a fresh venv, a system
    Python), and nothing from the system site-packages is assumed (issue #15 item 23)."""
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-compile", "-q",
                    "--target", str(target), str(wheel)], check=True)
    workdir = tmp_path / "elsewhere"
    workdir.mkdir()
    script = (
        "import camp_mujoco, sys\n"
        "from camp_mujoco.scenario import load_scenario\n"
        "from camp_mujoco.resources import data_dir, models_dir\n"
        f"assert camp_mujoco.__file__.startswith({str(target)!r}), camp_mujoco.__file__\n"
        f"assert str(data_dir()).startswith({str(target)!r}), data_dir()\n"
        "assert (models_dir() / 'husky' / 'robot.xml').is_file()\n"
        "s = load_scenario('default')\n"
        "m = s.radio_map\n"
        "assert m.metadata['scenario_hash'] == s.hash\n"
        f"assert str(s.radio_map_path).startswith({str(target)!r})\n"
        "print(s.name, m.rsrp_dbm.shape)\n"
    )
    env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
           "PYTHONPATH": str(target)}
    result = subprocess.run([sys.executable, "-c", script], cwd=workdir, env=env,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("thesis (2, 200, 200)")
    cli = subprocess.run([sys.executable, "-m", "camp_mujoco", "scenario", "list"], cwd=workdir,
                         env=env, capture_output=True, text=True)
    assert cli.returncode == 0, cli.stderr
    assert "thesis" in cli.stdout
    script_path = target / "bin" / "camp"
    assert script_path.is_file()  # the console script is part of the wheel
    cli = subprocess.run([sys.executable, str(script_path), "scenario", "list"], cwd=workdir,
                         env=env, capture_output=True, text=True)
    assert cli.returncode == 0 and "thesis" in cli.stdout, cli.stderr
