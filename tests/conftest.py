"""Shared test set-up: headless rendering is selected before anything imports mujoco."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
