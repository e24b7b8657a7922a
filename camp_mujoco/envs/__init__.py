"""Gymnasium environments of camp-mujoco, registered on ``import camp_mujoco``.

| id | class | backend |
|---|---|---|
| ``camp_mujoco/CampNav-v0`` | `CampNavEnv` | kinematic (fast training) |
| ``camp_mujoco/CampNavMujoco-v0`` | `CampNavMujocoEnv` | MuJoCo physics + Ruckig tracker |

``camp_mujoco/CampNav-v0`` also has a native vector env, `CampNavVectorEnv`
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``).

Both take the same keyword arguments (see `CampNavEnv`) and end episodes at 1000 decisions.
"""

from camp_mujoco.envs.registration import (ENV_IDS, MAX_EPISODE_STEPS, VECTOR_ENTRY_POINTS,
                                           register_envs)

__all__ = ["ENV_IDS", "VECTOR_ENTRY_POINTS", "MAX_EPISODE_STEPS", "register_envs"]
