"""camp-mujoco: communication-aware motion planning in a MuJoCo warehouse.

Importing the package (or any module of it) does two things and imports nothing else:

- it selects the headless EGL backend for MuJoCo rendering (``MUJOCO_GL=egl``) unless the
  user already chose one; this must happen before mujoco is imported;
- it registers the Gymnasium environments (`camp_mujoco.envs.ENV_IDS`) without importing
  gymnasium itself: at once if gymnasium is already imported, otherwise right after
  gymnasium's own import finishes (a one-shot import hook, `_RegisterWithGymnasium`). So
  ``import camp_mujoco; import gymnasium as gym; gym.make("camp_mujoco/CampNav-v0")``
  works in either import order, while ``import camp_mujoco.radio`` or
  ``import camp_mujoco.agents`` loads neither gymnasium nor mujoco.
"""

import importlib.abc
import importlib.util
import os
import sys

# Must happen before anything imports mujoco: the GL backend is fixed at import time.
os.environ.setdefault("MUJOCO_GL", "egl")

from camp_mujoco._version import __version__  # noqa: E402

__all__ = ["ENV_IDS", "__version__"]


def _register() -> None:
    # registration imports no gymnasium at module level, so this works even when
    # gymnasium's first import comes from inside camp_mujoco.envs (partially imported then)
    from camp_mujoco.envs.registration import register_envs

    register_envs()


class _RegisterWithGymnasium(importlib.abc.MetaPathFinder):
    """Finds ``gymnasium`` through the other finders and registers our env ids as soon as
    its module has executed; removes itself from ``sys.meta_path`` on first use."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        spec.loader = _RegisteringLoader(spec.loader)
        return spec


class _RegisteringLoader(importlib.abc.Loader):
    def __init__(self, loader):
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module):
        # the module keeps its own loader (importlib.resources and friends look at it)
        module.__loader__ = self._loader
        if module.__spec__ is not None:
            module.__spec__.loader = self._loader
        self._loader.exec_module(module)
        _register()


if "gymnasium" in sys.modules:
    _register()
elif not any(isinstance(f, _RegisterWithGymnasium) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterWithGymnasium())


def __getattr__(name):
    if name == "ENV_IDS":  # the env ids, without importing gymnasium at package import
        from camp_mujoco.envs.registration import ENV_IDS

        return ENV_IDS
    raise AttributeError(f"module 'camp_mujoco' has no attribute {name!r}")
