"""The Gymnasium ids of camp-mujoco and their registration (`register_envs`).

This module imports nothing at import time (gymnasium only inside `register_envs`), so the
package root can register the ids from gymnasium's own import (see ``camp_mujoco/__init__``)
even while ``camp_mujoco.envs`` itself is being imported.
"""

__all__ = ["ENV_IDS", "VECTOR_ENTRY_POINTS", "MAX_EPISODE_STEPS", "register_envs"]

#: Decisions per episode before truncation (thesis §3.3.1).
MAX_EPISODE_STEPS = 1000

#: id -> entry point (a creator that also offers ``render_mode="human"``, see
#: `camp_nav.make_camp_nav`); the class is ``CampNavEnv`` / ``CampNavMujocoEnv``.
ENV_IDS = {
    "camp_mujoco/CampNav-v0": "camp_mujoco.envs.camp_nav:make_camp_nav",
    "camp_mujoco/CampNavMujoco-v0": "camp_mujoco.envs.camp_nav:make_camp_nav_mujoco",
}

#: id -> native vector env (``gym.make_vec(id, num_envs=N,
#: vectorization_mode="vector_entry_point")``).
VECTOR_ENTRY_POINTS = {
    "camp_mujoco/CampNav-v0": "camp_mujoco.envs.camp_nav_vector:CampNavVectorEnv",
}


def register_envs() -> None:
    """Register every id of `ENV_IDS` (idempotent)."""
    import gymnasium

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point,
                               vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id),
                               max_episode_steps=MAX_EPISODE_STEPS)
