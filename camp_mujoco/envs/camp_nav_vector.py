"""CampNav for N robots in one numpy step: the native vector env of ``camp_mujoco/CampNav-v0``."""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from camp_mujoco.envs.camp_nav import _RESET_OPTIONS, _as_reward_params, _as_weights
from camp_mujoco.envs.readout import (STEP_INFO_TYPES, info_arrays, observation_space,
                                      observation_structure, observations, step_info_arrays)
from camp_mujoco.envs.reward import FULL_REWARD, RewardParams, RewardWeights
from camp_mujoco.envs.task_model import HEADINGS_RAD, TaskModel, TaskState
from camp_mujoco.robot.params import RobotParams
from camp_mujoco.robot.tracker import wrap_angle
from camp_mujoco.scenario import Scenario, load_scenario
from camp_mujoco.sim import make_backend

__all__ = ["CampNavVectorEnv", "sample_start_poses"]

#: info entries present only after a decision (False in their ``_key`` mask on a reset).
STEP_ONLY_KEYS = tuple(STEP_INFO_TYPES)


def sample_start_poses(layout, rngs: Sequence[np.random.Generator]) -> np.ndarray:
    """(R, 3) start poses (x, y, yaw) [m, m, rad] for R robots, each from its own generator
    in ``rngs`` exactly as `CampNavEnv` draws one: ``layout.sample_free(rng, 1)`` (here
    `Layout.sample_free_each`, all robots' first tries at once), then
    ``rng.uniform(-pi, pi)`` wrapped as ``Backend.reset`` does (bit for bit, and the
    generators end in the same state; tested against those calls).

    Raises:
        ValueError: a robot found no free position (as ``sample_free``).
    """
    xy = layout.sample_free_each(rngs)
    n = len(xy)
    poses = np.empty((n, 3))
    poses[:, :2] = xy
    # rng.uniform(-pi, pi) is -pi + (pi - -pi) * rng.random() in numpy
    yaw_span = math.pi - -math.pi
    poses[:, 2] = [wrap_angle(-math.pi + yaw_span * rng.random()) for rng in rngs]
    return poses


class CampNavVectorEnv(VectorEnv):
    """``num_envs`` independent CampNav robots on one scenario, stepped together.

    ## Description

    The task of `camp_mujoco.envs.camp_nav.CampNavEnv` (kinematic backend), for N robots
    in one call of the vectorised task model (`camp_mujoco.envs.task_model.TaskModel`):
    robot i with seed ``s_i`` and actions ``a_i`` returns exactly (bit for bit) what
    ``gym.make("camp_mujoco/CampNav-v0")`` returns for ``reset(seed=s_i)`` and the same
    actions, with ``reset()`` after each episode end (tested over episodes with
    handovers, collisions and goal arrivals). Robots do not interact.

    ## Spaces

    ``single_action_space`` ``Discrete(8)``, ``action_space`` ``MultiDiscrete([8] * N)``;
    ``single_observation_space`` the single env's ``Box`` (x, y [m], optionally the yaw
    [rad], serving RSRP [dBm] and serving cell index), ``observation_space`` that batched
    to (N, d) float32.

    ## Rewards, Episode End

    As `CampNavEnv`: ``reward`` (N,) is the weighted sum of the terms in ``info``;
    terminated at the goal or on a collision, truncated after ``max_episode_steps``
    decisions (1000; ``gym.make_vec`` passes the registry's value), also when that decision
    terminated, as gymnasium's ``TimeLimit`` does for the single env.

    ## Autoreset

    Gymnasium 1.x ``AutoresetMode.NEXT_STEP`` (the default of gymnasium's own vector envs
    in the installed 1.4): the step after a robot's episode ended resets that robot (its
    action is ignored) and returns its first observation with reward 0, terminated and
    truncated False, and the reset's info. The robot's generator continues, as
    ``CampNavEnv.reset()`` without a seed does.

    ## Seeding

    ``reset(seed=s)`` seeds robot i with ``s + i``; ``reset(seed=[s_0, ..., s_N-1])``
    seeds each (None: from entropy). ``options``: ``{"start": (N, 3) poses (x, y, yaw)}``
    and/or ``{"reset_mask": (N,) bool}`` (reset only those robots; the others keep their
    episode and return their current observation, reward 0).

    ## Info

    A dict of arrays over robots, the single env's keys: ``rsrp_dbm`` (N, C),
    ``serving_cell``, ``serving_cell_name`` (object), ``serving_rsrp_dbm``, ``handover``,
    ``handovers``, ``handover_count``, ``sinr_db``, ``throughput_mbps``, ``distance_m``,
    ``goal_distance_m``, ``collided``, ``is_success``, ``time_s`` (N,), ``pose`` (N, 3),
    and after a decision ``reward_delay``, ``reward_signal``, ``reward_handover`` (N,),
    ``path_serving_rsrp_dbm``, ``path_dt_s`` (N, S) padded and ``path_samples`` (N,) (see
    `camp_mujoco.envs.task_model`). Every key ``k`` has a mask ``info["_" + k]`` (N,)
    bool, as gymnasium's vector envs produce: the step-only keys are False (and 0) for a
    robot that was reset in this call.

    ## Arguments

    | parameter | type | default | meaning |
    |---|---|---|---|
    | ``num_envs`` | int | 1 | number of robots N >= 1 |
    | ``scenario`` | str, Path or Scenario | ``"default"`` | as `CampNavEnv` |
    | ``max_episode_steps`` | int or None | 1000 | truncation (None: never) |
    | ``step_length``, ``reward_weights``, ``reward_params``, ``observe_heading``, ``observe_radio``, ``robot_params`` | | | as `CampNavEnv` |
    | ``render_mode`` | None | None | rendering is not supported (use the single env) |
    | ``observe_scan``, ``lidar``, ``action_mask``, ``mask_margin``, ``empty_mask`` | | off | local sensing is not supported: any of them set is a ``ValueError`` (use ``vectorization_mode="sync"`` over the single env) |

    ## Version History

    - v0: initial version (the native vector env of ``camp_mujoco/CampNav-v0``).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, scenario: str | Any = "default", *,
                 max_episode_steps: int | None = 1000, step_length: float = 1.0,
                 reward_weights: RewardWeights | tuple | dict = FULL_REWARD,
                 reward_params: RewardParams | dict | None = None,
                 observe_heading: bool = False, observe_radio: bool = False,
                 robot_params: RobotParams | None = None, render_mode: str | None = None,
                 observe_scan: bool = False, lidar=None, action_mask: bool = False,
                 mask_margin: float | None = None, empty_mask: str | None = None):
        sensing = {name: value for name, value, unset in (
            ("observe_scan", observe_scan, not observe_scan),
            ("action_mask", action_mask, not action_mask), ("lidar", lidar, lidar is None),
            ("mask_margin", mask_margin, mask_margin is None),
            ("empty_mask", empty_mask, empty_mask is None)) if not unset}
        if sensing:
            raise ValueError(
                f"CampNavVectorEnv has no local sensing (got {sensing}): the lidar scan and "
                "action mask are per-robot ray casts of the single env; use "
                "gym.make_vec(..., vectorization_mode='sync') (or 'async'), which steps N "
                "single CampNav envs that take these arguments")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"CampNavVectorEnv does not render (render_mode must be None, "
                             f"got {render_mode!r}); render a single CampNav env instead")
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or not
                                              isinstance(max_episode_steps, (int, np.integer))
                                              or max_episode_steps < 1):
            raise ValueError(f"max_episode_steps must be an int >= 1 or None, got "
                             f"{max_episode_steps!r}")
        step_length = float(step_length)
        if not math.isfinite(step_length) or step_length <= 0:
            raise ValueError(f"step_length must be a finite number > 0 [m], got {step_length!r}")
        self.num_envs = n = int(num_envs)
        self.render_mode = None
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.scenario: Scenario = (scenario if isinstance(scenario, Scenario)
                                   else load_scenario(scenario))
        self.layout = self.scenario.layout
        self.radio_map = self.scenario.radio_map
        self.observe_heading, self.observe_radio = bool(observe_heading), bool(observe_radio)
        # validates start poses exactly as the single env's backend does
        self._validator = make_backend("kinematic", self.layout, params=robot_params)
        self.robot_params = self._validator.params
        self.model = TaskModel(self.scenario, step_length=step_length,
                               reward_weights=_as_weights(reward_weights),
                               reward_params=_as_reward_params(reward_params),
                               robot_params=self.robot_params)
        self.step_length = step_length
        self.observation_structure = observation_structure(self.observe_heading,
                                                           self.observe_radio)
        self.single_observation_space = observation_space(
            self.layout, self.radio_map.n_cells, self.observation_structure)
        self.single_action_space = spaces.Discrete(len(HEADINGS_RAD))
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._state: TaskState | None = None
        self._rsrp = np.zeros((n, self.radio_map.n_cells))
        self._steps = np.zeros(n, dtype=int)
        self._distance = np.zeros(n)
        self._handover_count = np.zeros(n, dtype=int)
        self._reached = np.zeros(n, dtype=bool)
        self._collided = np.zeros(n, dtype=bool)
        self._autoreset = np.zeros(n, dtype=bool)

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        n = self.num_envs
        options = {} if options is None else dict(options)
        unknown = set(options) - _RESET_OPTIONS - {"reset_mask"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: "
                             f"{sorted(_RESET_OPTIONS | {'reset_mask'})}")
        mask = np.ones(n, dtype=bool)
        if "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,) or mask.dtype != bool:
                raise ValueError(f"options['reset_mask'] must be {n} bools, got "
                                 f"{options['reset_mask']!r}")
            if self._state is None and not mask.all():
                raise ValueError("the first reset must reset every robot")
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int, None or {n} seeds, got {seed!r}")
        starts = None
        if "start" in options:
            starts = np.asarray(options["start"], dtype=float)
            if starts.ndim == 2 and starts.shape[1] == 2:
                starts = np.column_stack([starts, np.zeros(len(starts))])
            if starts.shape != (n, 3):
                raise ValueError(f"options['start'] must be ({n}, 3) poses (x, y, yaw), got "
                                 f"shape {starts.shape}")
        for i in np.flatnonzero(mask).tolist():
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seeds[i])
        self._reset_rows(np.flatnonzero(mask), starts)
        self._autoreset[:] = False
        obs = self._observe()
        return obs, self._info(None, mask)

    def _reset_rows(self, rows: np.ndarray, starts: np.ndarray | None) -> None:
        """Draw (or take) start poses of ``rows`` and begin their episodes."""
        if not rows.size:
            return
        if starts is not None:  # checked (finite, collision-free) as the single env does
            poses = np.array([self._validator.reset(*(float(v) for v in starts[i]))
                              for i in rows.tolist()], dtype=float).reshape(-1, 3)
        else:
            poses = sample_start_poses(self.layout, [self._rngs[i] for i in rows.tolist()])
        fresh, rsrp = self.model.reset(poses[:, 0], poses[:, 1], poses[:, 2])
        if self._state is None:
            self._state = fresh
        else:
            for field, value in zip(self._state, fresh):
                field[rows] = value
        self._rsrp[rows] = rsrp
        self._steps[rows] = 0
        self._distance[rows] = 0.0
        self._handover_count[rows] = 0
        self._reached[rows] = False
        self._collided[rows] = False

    # ------------------------------------------------------------------- step
    def step(self, actions):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        a = np.asarray(actions)
        if a.shape != (n,) or a.dtype.kind not in "iu":  # the range: checked by the model
            raise ValueError(f"actions must be {n} ints in [0, 7] (shape ({n},)), got "
                             f"{actions!r}")
        resetting = self._autoreset
        # every robot is stepped (robots are independent: a robot's numbers do not depend
        # on the others), then the robots whose episode had ended are reset over their
        # (discarded) decision: cheaper than gathering and scattering the others' rows
        nxt, out = self.model.step(self._state, a.astype(np.intp, copy=False))
        self._state = nxt
        self._rsrp = out.rsrp_dbm
        self._distance += out.distance_m
        self._handover_count += out.handovers
        self._reached = out.reached
        self._collided = out.collided
        self._steps += 1
        reward = out.reward
        terminated = out.reached | out.collided
        if self.max_episode_steps is not None:
            # as gymnasium's TimeLimit: truncated at the limit, terminated or not
            truncated = self._steps >= self.max_episode_steps
        else:
            truncated = np.zeros(n, dtype=bool)
        reset_rows = resetting.nonzero()[0]
        if reset_rows.size:
            reward[reset_rows] = 0.0
            terminated[reset_rows] = False
            truncated[reset_rows] = False
            self._reset_rows(reset_rows, None)
        self._autoreset = terminated | truncated
        return self._observe(), reward, terminated, truncated, self._info(out, resetting)

    # --------------------------------------------------------- obs and info
    def _observe(self) -> np.ndarray:
        return observations(self.single_observation_space, self.observation_structure,
                            self._state, self._rsrp)

    def _info(self, out, reset_rows: np.ndarray) -> dict:
        """The info dict (`readout`), with a ``_key`` mask for every key; the step-only
        keys when ``out`` is the decision's `StepOutcome` of every robot (0 and masked off
        for the robots in ``reset_rows`` (N,) bool, which were reset instead)."""
        n = self.num_envs
        handovers = np.zeros(n, dtype=int) if out is None else out.handovers
        if out is not None and reset_rows.any():
            handovers = np.where(reset_rows, 0, handovers)
        info = info_arrays(self.model, self._state, self._rsrp, handovers=handovers,
                           handover_count=self._handover_count, distance_m=self._distance,
                           reached=self._reached, collided=self._collided)
        all_rows = np.ones(n, dtype=bool)
        for key in list(info):
            info["_" + key] = all_rows
        if out is not None:
            extra = step_info_arrays(out)  # the outcome's own arrays (made for this step)
            rows = reset_rows.nonzero()[0]
            if rows.size:
                for value in extra.values():
                    value[rows] = 0
            mask = ~reset_rows
            for key, value in extra.items():
                info[key] = value
                info["_" + key] = mask
        return info

    def close_extras(self, **kwargs) -> None:
        """Nothing to release (no renderer, no subprocess)."""
