"""Gymnasium environments of camp-mujoco, registered on ``import camp_mujoco``.

| id | class | backend |
|---|---|---|
| ``camp_mujoco/CampNav-v0`` | `CampNavEnv` | kinematic (fast training) |
| ``camp_mujoco/CampNavMujoco-v0`` | `CampNavMujocoEnv` | MuJoCo physics + Ruckig tracker |

Both take the same keyword arguments (see `CampNavEnv`) and end episodes at 1000 decisions.
"""

import gymnasium

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "register_envs"]

#: Decisions per episode before truncation (thesis §3.3.1).
MAX_EPISODE_STEPS = 1000

ENV_IDS = {
    "camp_mujoco/CampNav-v0": "camp_mujoco.envs.camp_nav:CampNavEnv",
    "camp_mujoco/CampNavMujoco-v0": "camp_mujoco.envs.camp_nav:CampNavMujocoEnv",
}


def register_envs() -> None:
    """Register every id of `ENV_IDS` (idempotent)."""
    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point,
                               max_episode_steps=MAX_EPISODE_STEPS)
