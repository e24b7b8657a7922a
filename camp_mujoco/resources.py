"""Where the shipped data and models live, in a checkout and in an installed wheel.

In a wheel, ``models/`` and ``data/`` are copied into the package (see pyproject.toml);
in a source checkout or editable install they sit beside the package directory.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _find(name: str) -> Path:
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"camp_mujoco cannot find its '{name}/' directory (looked in {_PACKAGE_DIR / name} "
        f"and {_PACKAGE_DIR.parent / name}); the installation is incomplete"
    )


def data_dir() -> Path:
    """Directory holding the shipped scenario TOML files and their radio maps."""
    return _find("data")


def models_dir() -> Path:
    """Directory holding the MJCF models (``husky/robot.xml`` ...)."""
    return _find("models")
