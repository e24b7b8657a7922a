"""camp-mujoco: communication-aware motion planning in a MuJoCo warehouse.

Importing the package selects the headless EGL backend for MuJoCo rendering (unless the
user already chose one) and registers the Gymnasium environments.
"""

import os

# Must happen before anything imports mujoco: the GL backend is fixed at import time.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

from camp_mujoco.envs import ENV_IDS, register_envs  # noqa: E402  (after MUJOCO_GL)

register_envs()

__all__ = ["ENV_IDS", "__version__"]
