"""CampNav: reach the goal in a 5G warehouse while keeping the link strong and stable."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from camp_mujoco.envs.readout import (info_row, observation_space, observation_structure,
                                      observations)
from camp_mujoco.envs.reward import FULL_REWARD, RewardParams, RewardWeights
from camp_mujoco.envs.sensing import DEFAULT_MASK_MARGIN_M, LocalSensing
from camp_mujoco.envs.task_model import HEADINGS_RAD, RADIO_STRIDE, TaskModel
from camp_mujoco.robot.params import RobotParams
from camp_mujoco.scenario import Scenario, load_scenario
from camp_mujoco.sim import make_backend
from camp_mujoco.world.lidar import LidarParams

__all__ = ["CampNavEnv", "CampNavMujocoEnv", "HEADINGS_RAD", "HEADING_NAMES", "RADIO_STRIDE",
           "RENDER_TIME_LAPSE", "make_camp_nav", "make_camp_nav_mujoco", "as_action"]

HEADING_NAMES = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")

#: Recorded videos (``RecordVideo``, one frame per decision) play this many times faster
#: than simulated time: ``render_fps = RENDER_TIME_LAPSE / decision_duration_s`` (4 fps for
#: 3 s decisions, so a 100-decision episode is a 25 s video).
RENDER_TIME_LAPSE = 12.0

#: Documented agreement of the two backends: the same 10 decisions from the same start end
#: within this distance [m] and heading [rad] of each other (measured: about 0.13 m and
#: under 1 degree, benchmarks/results/physics_throughput.md).
BACKEND_POSITION_TOLERANCE_M = 0.3
BACKEND_HEADING_TOLERANCE_RAD = math.radians(3.0)

_RESET_OPTIONS = {"start"}

# the (1,) action array of each action for the task model (read-only, shared)
_ACTION_ARRAYS = [np.array([a]) for a in range(len(HEADINGS_RAD))]
for _a in _ACTION_ARRAYS:
    _a.setflags(write=False)


def as_action(action) -> int:
    """``action`` as an int in [0, 7]: a Python or numpy integer, a 0-d integer array or an
    integral float; anything else (a bool, a shape-(1,) array, a string) is a ValueError."""
    if type(action) is int and 0 <= action < 8:  # the common case first
        return action
    value = None
    if isinstance(action, (bool, np.bool_)):
        value = None
    elif isinstance(action, (int, np.integer)):
        value = int(action)
    elif isinstance(action, (float, np.floating)) and math.isfinite(action) \
            and float(action).is_integer():
        value = int(action)
    elif isinstance(action, np.ndarray) and action.shape == () and action.dtype.kind in "iu":
        value = int(action)
    if value is None or not 0 <= value < 8:
        raise ValueError(f"action must be an int in [0, 7], got {action!r}"
                         + (f" (an array of shape {action.shape})"
                            if isinstance(action, np.ndarray) else ""))
    return value


class CampNavEnv(gym.Env):
    """Communication-aware navigation in a warehouse, on the fast kinematic backend.

    ## Description

    A Husky-like skid-steer robot must drive from a random start to a fixed goal in a
    warehouse with shelf racks, while the 5G link matters: the reward favours strong
    serving-cell RSRP and penalises handovers between cells (thesis §3.3.1, §4.2, eq. 4.1
    and 4.2). The radio map is unknown to the agent: it only sees what it measures. Each
    decision picks one of 8 compass headings; a Ruckig-smoothed heading tracker turns the
    robot toward it and drives ``step_length`` metres (1.0 m by default). Decisions are
    rest-to-rest and last a fixed ``RobotParams.decision_duration_s`` (3.0 s: 150 control
    ticks at 50 Hz): the robot starts at rest settled on its previous heading and ends at
    rest settled on the new one, so a decision's outcome depends on the position and the
    heading change only (the thesis's position state is Markov up to the heading). A turn
    of up to 45 degrees covers the full step, 90 degrees about 0.7-0.8 m, a reversal about
    0.25 m (turning costs time). 1000 decisions are 3000 s of simulated time. This class
    runs the kinematic backend (the exact closed loop of the same tracker and limits,
    tabulated over the heading change, collisions on the inflated occupancy grid); the
    subclass `CampNavMujocoEnv` runs MuJoCo physics.

    The decision itself (motion, goal test, radio, A3 rule, reward) is
    `camp_mujoco.envs.task_model.TaskModel.step` for one robot: the same function as the
    native vector env (`camp_mujoco.envs.camp_nav_vector.CampNavVectorEnv`, reachable with
    ``gym.make_vec("camp_mujoco/CampNav-v0", num_envs=N,
    vectorization_mode="vector_entry_point")``) and the oracle's lookahead; the MuJoCo env
    takes the motion from physics and the rest from the same model.

    ## Action Space

    ``Discrete(8)``: heading ``a * 45 deg`` counter-clockwise from east
    (0 E, 1 NE, 2 N, 3 NW, 4 W, 5 SW, 6 S, 7 SE). Accepted: a Python or numpy integer, a
    0-d integer array, an integral float; anything else (a bool, a shape-(1,) array, a
    string, an integer outside 0..7) is a ``ValueError`` naming the action.

    ## Observation Space

    ``Box(float32)``; the thesis state is the position alone:

    | index | observation | unit | bounds | present |
    |---|---|---|---|---|
    | 0 | x, east | m | [0, hall width] | always |
    | 1 | y, north | m | [0, hall depth] | always |
    | next | heading (yaw) | rad | [-pi, pi] | ``observe_heading=True`` |
    | next | RSRP of the serving cell, measured at the robot | dBm | [-160, -30] | ``observe_radio=True`` |
    | next | serving cell index | - | [0, n_cells - 1] | ``observe_radio=True`` |
    | next B | lidar ranges, beam ``i`` at ``beam_angles(lidar)[i]`` counter-clockwise from the robot's forward axis (default 32 beams, 11.25 deg apart, beam 0 straight ahead) | m | [0, ``lidar.range_max``] | ``observe_scan=True`` |

    The scan is taken at rest at the end of each decision (and at reset): on the kinematic
    env exact ray casts on the layout, on the MuJoCo env ``mj_multiRay`` from the Husky's
    ``lidar`` site (`camp_mujoco.sim.lidar`), plus Gaussian range noise of ``lidar.noise_std``
    drawn from the env's seeded generator, clipped to [0, ``range_max``].

    ## Rewards

    ``reward = w_delay * R_delay + w_signal * R_signal + w_handover * R_handover`` (eq. 4.2),
    see `camp_mujoco.envs.reward` for the exact terms:

    - ``R_delay`` (eq. 4.1): +100 on reaching the goal, -100 on collision, otherwise
      ``-(d_after - d_before) / step_length - epsilon`` (progress toward the goal is
      positive; ``epsilon`` = 0.05 per decision is the time cost).
    - ``R_signal = 0.1 * (q^2 - 1)`` with ``q`` the serving RSRP averaged along the decision's
      path, normalised over -120..-60 dBm: in [-0.1, 0].
    - ``R_handover = -10`` per serving-cell change decided by the A3 rule (hysteresis,
      offset, time-to-trigger of the scenario) along the path, tick by tick.

    ``info`` carries each unweighted term (``reward_delay``, ``reward_signal``,
    ``reward_handover``) and ``reward`` equals their weighted sum.

    ## Info

    ``rsrp_dbm`` (C,) per cell at the robot [dBm]; ``serving_cell`` (A3-tracked) and
    ``serving_cell_name``; ``serving_rsrp_dbm``; ``handover`` (bool) and ``handovers`` (this
    decision), ``handover_count`` (episode); ``sinr_db``; ``throughput_mbps``;
    ``distance_m`` (travelled this episode); ``goal_distance_m``; ``collided``;
    ``is_success``; ``time_s`` (simulated); ``pose`` (x, y, yaw); after a step also
    ``path_serving_rsrp_dbm`` (S,) and ``path_dt_s`` (S,): the serving RSRP measured every
    40 ms along the decision's path and the time each sample stands for, both of the fixed
    length S = ceil(150 / 2) = 75 (so gymnasium's vector envs can stack them), and
    ``path_samples``, the number of valid samples: a decision cut short at the goal or by
    a collision has fewer, and the rest is padding that repeats the last sample with a
    time of 0 s (so time-weighted means, minima and time-below statistics over the whole
    arrays equal those over the valid samples).
    ``action_mask`` (``action_mask=True``): int8 (8,), 1 for each heading whose decision
    would not hit an obstacle the lidar sees (`camp_mujoco.envs.action_mask`); with
    ``empty_mask="least_bad"``, when none is clear, 1 for the heading(s) of largest
    clearance instead; the same as `action_masks()`. The mask is information: a masked heading can still be stepped and
    still collides (`camp_mujoco.envs.safety.SafetyFilter` replaces it).

    ## Starting State

    The robot rests at a position drawn uniformly from the scenario's collision-free start
    region, with a uniform random yaw, both from ``reset(seed=...)``'s generator. Pass
    ``options={"start": (x, y, yaw)}`` to start at a given pose instead (evaluation starts).
    The serving cell at the start is the strongest one.

    ## Episode End

    Terminated when the robot comes within the goal tolerance (at any control tick of a
    decision) or touches a shelf or wall (the robot stops there; it never passes through).
    Truncated by the registry's ``max_episode_steps`` (1000 decisions, as in the thesis).

    ## Rendering

    ``render_mode="rgb_array"``: ``render()`` returns the frame of ``render_view``.
    ``metadata["render_fps"]`` is a time-lapse: ``RENDER_TIME_LAPSE`` (12) decisions' worth
    of simulated time per second of video, 4 fps for 3 s decisions, so ``RecordVideo`` (one
    frame per decision) writes watchable videos (a 100-decision episode plays in 25 s).
    For the motion inside decisions wrap the env in
    `camp_mujoco.envs.rendering.ContinuousFrames` (``fps`` frames per simulated second,
    rendered from the live physics on MuJoCo; ``render_mode`` ``"rgb_array_list"``,
    ``render_fps = fps * speed``). ``gym.make(..., render_mode="human")`` shows the frames in a pygame window through
    gymnasium's ``HumanRendering`` when pygame is installed, and raises
    ``DependencyNotInstalled`` at make time otherwise (the registry's entry point,
    `make_camp_nav`, declares both modes; the class itself renders ``"rgb_array"`` only).
    ``close()`` releases the renderers (the map canvas, MuJoCo's off-screen contexts) and
    leaves the env usable: the next ``reset()`` or ``render()`` rebuilds what it needs.

    ## Arguments

    | parameter | type | default | meaning |
    |---|---|---|---|
    | ``scenario`` | str or Path | ``"default"`` | shipped scenario name or TOML path |
    | ``render_mode`` | str or None | None | ``"rgb_array"`` or None (``"human"`` through ``gym.make``) |
    | ``step_length`` | float | 1.0 | target distance of one decision [m], > 0 |
    | ``reward_weights`` | RewardWeights, (3,) or dict | (1, 1, 1) | (alpha, beta, gamma) of eq. 4.2 |
    | ``reward_params`` | RewardParams or dict | defaults | constants of the reward terms |
    | ``observe_heading`` | bool | False | append the yaw to the observation |
    | ``observe_radio`` | bool | False | append the serving RSRP and cell index |
    | ``observe_scan`` | bool | False | append the lidar ranges |
    | ``lidar`` | LidarParams, dict or None | 32 beams, 360 deg, 10 m, no noise | the lidar (`camp_mujoco.world.lidar.LidarParams`) |
    | ``action_mask`` | bool | False | put ``info["action_mask"]`` in every info (`action_masks()` works either way) |
    | ``mask_margin`` | float | 0.05 | extra clearance of the mask [m], >= 0, beyond the robot radius and the beam-gap allowance (plus 3 x the range noise std) |
    | ``empty_mask`` | str | ``"zeros"`` | the mask when every heading is blocked: all zeros, or ``"least_bad"``: the heading(s) of largest clearance (never empty) |
    | ``robot_params`` | RobotParams or None | defaults | robot limits and tracker timing |
    | ``render_view`` | str or None | ``"map"`` | ``"map"`` (top-down OpenCV view); MuJoCo env also ``"follow"``, ``"top_down"``, ``"follow+map"`` |
    | ``render_width``, ``render_height`` | int | 640, 480 | frame size [px] |

    ## Version History

    - v0: initial version. Revised without a version bump (dynamics, rewards and
      observations unchanged: the recorded reference trajectories still match to 1e-12):
      the per-path info arrays are padded to a fixed length with ``path_samples``,
      ``render_fps`` is the 12x time-lapse (was 1/3), ``close()`` is not final, ``"human"``
      fails at make time without pygame, bad actions are a ``ValueError``;
      ``observe_scan``, ``lidar``, ``action_mask``, ``mask_margin``, ``empty_mask`` and
      `action_masks()` added as opt-in options (defaults unchanged).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_TIME_LAPSE / 3.0}
    backend_name = "kinematic"
    render_views: tuple[str, ...] = ("map",)
    default_render_view = "map"

    def __init__(self, scenario: str | Any = "default", *, render_mode: str | None = None,
                 step_length: float = 1.0,
                 reward_weights: RewardWeights | tuple | dict = FULL_REWARD,
                 reward_params: RewardParams | dict | None = None,
                 observe_heading: bool = False, observe_radio: bool = False,
                 robot_params: RobotParams | None = None, render_view: str | None = None,
                 render_width: int = 640, render_height: int = 480,
                 observe_scan: bool = False, lidar: LidarParams | dict | None = None,
                 action_mask: bool = False, mask_margin: float = DEFAULT_MASK_MARGIN_M,
                 empty_mask: str = "zeros"):
        self._init_kwargs = dict(
            scenario=scenario, render_mode=render_mode, step_length=step_length,
            reward_weights=reward_weights, reward_params=reward_params,
            observe_heading=observe_heading, observe_radio=observe_radio,
            robot_params=robot_params, render_view=render_view, render_width=render_width,
            render_height=render_height, observe_scan=observe_scan, lidar=lidar,
            action_mask=action_mask, mask_margin=mask_margin, empty_mask=empty_mask)
        self.lidar = LidarParams.from_value(lidar)  # ValueError names a bad field
        mask_margin = float(mask_margin)
        if not math.isfinite(mask_margin) or mask_margin < 0:
            raise ValueError(f"mask_margin must be a finite number >= 0 [m], got {mask_margin!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        step_length = float(step_length)
        if not math.isfinite(step_length) or step_length <= 0:
            raise ValueError(f"step_length must be a finite number > 0 [m], got {step_length!r}")
        view = self.default_render_view if render_view is None else render_view
        if view not in self.render_views:
            raise ValueError(f"render_view must be one of {self.render_views} for "
                             f"{type(self).__name__}, got {render_view!r}")
        for name, value in (("render_width", render_width), ("render_height", render_height)):
            if isinstance(value, bool) or not isinstance(value, int) or not 16 <= value <= 4096:
                raise ValueError(f"{name} must be an int in [16, 4096], got {value!r}")

        self.scenario: Scenario = (scenario if isinstance(scenario, Scenario)
                                   else load_scenario(scenario))
        self.layout = self.scenario.layout
        self.radio_map = self.scenario.radio_map
        self.render_mode = render_mode
        self.render_view = view
        self.render_size = (render_width, render_height)
        self.step_length = step_length
        self.reward_weights = _as_weights(reward_weights)
        self.reward_params = _as_reward_params(reward_params)
        self.observe_heading = bool(observe_heading)
        self.observe_radio = bool(observe_radio)
        self.observe_scan = bool(observe_scan)
        self.emit_action_mask = bool(action_mask)

        self._robot_params_arg = robot_params
        self.sensing = None
        self.backend = self._make_backend()
        self.robot_params = self.backend.params
        # the lidar scan and action mask of the current decision (on `backend`, rebound
        # when a closed MuJoCo backend is rebuilt)
        self.sensing = LocalSensing(self.backend, self.lidar, HEADINGS_RAD, step_length,
                                    margin=mask_margin, empty_mask=empty_mask)
        self.metadata = dict(self.metadata,
                             render_fps=RENDER_TIME_LAPSE / self.robot_params.decision_duration_s)
        self.model = TaskModel(self.scenario, step_length=self.step_length,
                               reward_weights=self.reward_weights,
                               reward_params=self.reward_params, robot_params=self.robot_params)
        self.action_space = spaces.Discrete(len(HEADINGS_RAD))
        self.observation_structure = observation_structure(
            self.observe_heading, self.observe_radio,
            self.lidar.beams if self.observe_scan else 0)
        self.observation_space = observation_space(self.layout, self.radio_map.n_cells,
                                                   self.observation_structure,
                                                   scan_range_max=self.lidar.range_max)

        self._canvas = None
        self._episode: dict | None = None
        self._state = None  # TaskState of one robot
        self._rsrp = None  # (1, C) RSRP of every cell at the robot [dBm]

    def _make_backend(self):
        backend = make_backend(self.backend_name, self.layout,
                               base_stations=self.scenario.base_stations,
                               radio_map=self.radio_map, params=self._robot_params_arg)
        if self.sensing is not None:  # a rebuilt backend: the lidar moves to it
            self.sensing.bind(backend)
        return backend

    # ------------------------------------------------------------------ API
    @property
    def pose(self) -> tuple[float, float, float]:
        """The robot's pose (x [m], y [m], yaw [rad]) at rest."""
        return self.backend.pose

    @property
    def task_state(self):
        """The robot's `TaskState` (N = 1): pose, time, A3 serving cell and timers (a copy)."""
        if self._state is None:
            raise RuntimeError("call reset() first")
        return self._state.row(0)

    @property
    def serving_cell(self) -> int:
        """The A3 serving cell now."""
        return int(self._state.serving[0])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = {} if options is None else dict(options)
        unknown = set(options) - _RESET_OPTIONS
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; allowed: "
                             f"{sorted(_RESET_OPTIONS)}")
        if "start" in options:
            start = tuple(float(v) for v in options["start"])
            if len(start) == 2:
                start = (*start, 0.0)
            if len(start) != 3:
                raise ValueError(f"options['start'] must be (x, y) or (x, y, yaw), got "
                                 f"{options['start']!r}")
        else:
            x, y = self.layout.sample_free(self.np_random, 1)[0]
            start = (float(x), float(y), float(self.np_random.uniform(-math.pi, math.pi)))
        self._begin_episode(start)
        return self._get_obs(), self._get_info()

    def _begin_episode(self, start: tuple[float, float, float]) -> None:
        if self.backend is None:  # closed: the MuJoCo backend is rebuilt
            self.backend = self._make_backend()
        pose = self.backend.reset(*start)
        self.sensing.invalidate()
        self._state, self._rsrp = self.model.reset([pose[0]], [pose[1]], [pose[2]])
        self._episode = {
            "start": tuple(pose), "actions": [], "time_s": 0.0, "distance_m": 0.0,
            "rsrp": self._rsrp[0], "trail": [np.array([pose[:2]])], "return": 0.0,
            "reached": False, "collided": False, "handover_count": 0,
        }

    def step(self, action):
        episode = self._episode
        if episode is None:
            raise RuntimeError("call reset() before step()")
        action = as_action(action)
        if episode["reached"] or episode["collided"]:
            raise RuntimeError("the episode has terminated; call reset()")
        episode["actions"].append(action)
        self._state, out = self._decide(action)
        self.sensing.invalidate()  # the backend is at the decision's end pose
        self._rsrp = out.rsrp_dbm
        reward = out.reward.item(0)
        reached, collided = out.reached.item(0), out.collided.item(0)
        episode["distance_m"] += out.distance_m.item(0)
        episode["time_s"] = self._state.time_s.item(0)
        episode["rsrp"] = out.rsrp_dbm[0]
        episode["trail"].append(out.paths[0])
        episode["return"] += reward
        episode["reached"], episode["collided"] = reached, collided
        episode["handover_count"] += out.handovers.item(0)
        obs = self._get_obs()
        info = self._get_info(out=out)
        return obs, reward, reached or collided, False, info

    def _decide(self, action: int):
        """One decision through the task model: the kinematic env lets the model move the
        robot (its tabulated closed loop); the MuJoCo env overrides this with physics."""
        state, out = self.model.step(self._state, _ACTION_ARRAYS[action], want_paths=True)
        self.backend.place((state.x.item(0), state.y.item(0), state.yaw.item(0)))
        return state, out

    # --------------------------------------------------------- obs and info
    def _get_obs(self) -> np.ndarray:
        """The observation (`readout.observations` of the one robot; the lidar ranges of
        `sensing` with ``observe_scan``)."""
        scan = self.sensing.scan(self.np_random, copy=False)[None] if self.observe_scan else None
        return observations(self.observation_space, self.observation_structure,
                            self._state, self._rsrp, scan)[0]

    def _get_info(self, handovers: int = 0, terms: dict | None = None, *, out=None) -> dict:
        """The info dict now: after a step pass its `StepOutcome` as ``out``; without one
        (a reset, or a look at the current state) ``handovers`` is reported as this
        decision's count and ``terms``, if given, as the reward terms."""
        episode = self._episode
        info = info_row(self.model, self._state, self._rsrp,
                        handovers=out.handovers.item(0) if out is not None else int(handovers),
                        handover_count=episode["handover_count"],
                        distance_m=episode["distance_m"], reached=episode["reached"],
                        collided=episode["collided"], out=out)
        if out is None and terms is not None:
            info.update(reward_delay=float(terms["delay"]), reward_signal=float(terms["signal"]),
                        reward_handover=float(terms["handover"]))
        if self.emit_action_mask:
            info["action_mask"] = self.sensing.mask(self.np_random)
        return info

    def action_masks(self) -> np.ndarray:
        """bool (8,) mask of the current decision (the int8 ``info["action_mask"]`` as bools,
        the form sb3-contrib's MaskablePPO reads): True where the heading's decision would
        not hit an obstacle the lidar sees. Computed once per decision."""
        if self._episode is None:
            raise RuntimeError("call reset() before action_masks()")
        return self.sensing.mask(self.np_random).astype(bool)

    # --------------------------------------------------------------- render
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; returning None")
            return None
        if self._episode is None:
            raise RuntimeError("call reset() before render()")
        from camp_mujoco.envs.rendering import render_frame

        if self.backend is None:
            self.backend = self._make_backend()
            self.backend.reset(*self._episode["start"])
            for action in self._episode["actions"]:  # replay to the current state
                self.backend.step_decision(HEADINGS_RAD[action], self.step_length)
        return render_frame(self)

    def close(self):
        """Release the renderers (the map canvas; MuJoCo's off-screen contexts). The env
        stays usable: the next reset (or render) rebuilds what it needs."""
        self._canvas = None
        if self.backend_name != "kinematic" and getattr(self, "backend", None) is not None:
            self.backend.close()
            self.backend = None
        super().close()

    # --------------------------------------------------------------- pickle
    def __getstate__(self) -> dict:
        """Constructor arguments + the episode so far; unpickling replays it exactly
        (both backends are deterministic), then restores the generator state."""
        episode = self._episode
        return {
            "kwargs": self._init_kwargs,
            "np_random": self.np_random.bit_generator.state,
            "np_random_seed": getattr(self, "_np_random_seed", None),
            "episode": None if episode is None else (episode["start"], list(episode["actions"])),
        }

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state["kwargs"])
        if state["episode"] is not None:
            start, actions = state["episode"]
            self._begin_episode(start)
            for action in actions:
                self.step(action)
        self.np_random.bit_generator.state = state["np_random"]
        self._np_random_seed = state["np_random_seed"]


class CampNavMujocoEnv(CampNavEnv):
    """CampNav on MuJoCo physics: the Husky model in the generated warehouse scene.

    Everything of `CampNavEnv` holds (spaces, reward, episode end, arguments); the robot is
    the MJCF Husky (``models/husky/``) driven through its wheel velocity actuators by the
    same Ruckig heading tracker, collisions come from MuJoCo contacts, and ``render()``
    shows the off-screen camera over the RSRP-textured floor. ``render_view``: ``"follow"``
    (default), ``"top_down"`` (MuJoCo cameras), ``"map"`` (OpenCV top-down view) or
    ``"follow+map"`` (both side by side).

    ## Version History

    - v0: initial version.
    """

    backend_name = "mujoco"
    render_views = ("follow", "top_down", "map", "follow+map")
    default_render_view = "follow"

    def _decide(self, action: int):
        """Physics moves the robot; the task model does the goal test, radio and reward."""
        result = self.backend.step_decision(float(HEADINGS_RAD[action]), self.step_length)
        return self.model.step_paths(self._state, [result.positions], [result.times],
                                     [result.collided], [result.distance_m], [result.pose])


def _creator(cls):
    def make(render_mode: str | None = None, **kwargs):
        if render_mode != "human":
            return cls(render_mode=render_mode, **kwargs)
        try:
            import pygame  # noqa: F401
        except ImportError:
            raise gym.error.DependencyNotInstalled(
                "render_mode='human' shows the frames in a pygame window and needs pygame "
                "(pip install pygame); use render_mode='rgb_array' for frames as arrays") from None
        from gymnasium.wrappers import HumanRendering

        return HumanRendering(cls(render_mode="rgb_array", **kwargs))

    make.metadata = dict(cls.metadata, render_modes=["rgb_array", "human"])
    make.env_class = cls  # the class whose keyword arguments the creator takes
    make.__doc__ = (f"Registry entry point of `{cls.__name__}`: ``render_mode='human'`` is "
                    "gymnasium's HumanRendering over ``'rgb_array'`` when pygame is installed, "
                    "otherwise DependencyNotInstalled at make time.")
    return make


make_camp_nav = _creator(CampNavEnv)
make_camp_nav_mujoco = _creator(CampNavMujocoEnv)


def _as_weights(value) -> RewardWeights:
    if isinstance(value, RewardWeights):
        return value
    if isinstance(value, dict):
        unknown = set(value) - {"delay", "signal", "handover"}
        if unknown:
            raise ValueError(f"unknown reward_weights keys {sorted(unknown)}; allowed: "
                             "delay, signal, handover")
        return RewardWeights(**value)
    values = tuple(value)
    if len(values) != 3:
        raise ValueError(f"reward_weights must be (delay, signal, handover), got {value!r}")
    return RewardWeights(*map(float, values))


def _as_reward_params(value) -> RewardParams:
    if value is None:
        return RewardParams()
    if isinstance(value, RewardParams):
        return value
    if isinstance(value, dict):
        unknown = set(value) - set(RewardParams.__dataclass_fields__)
        if unknown:
            raise ValueError(f"unknown reward_params keys {sorted(unknown)}; allowed: "
                             f"{sorted(RewardParams.__dataclass_fields__)}")
        return RewardParams(**value)
    raise ValueError(f"reward_params must be a RewardParams, a dict or None, got {value!r}")
