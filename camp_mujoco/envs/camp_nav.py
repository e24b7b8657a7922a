"""CampNav: reach the goal in a 5G warehouse while keeping the link strong and stable."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from camp_mujoco.envs.reward import FULL_REWARD, RewardParams, RewardWeights, combine, reward_terms
from camp_mujoco.envs.sensing import DEFAULT_MASK_MARGIN_M, LocalSensing
from camp_mujoco.radio.handover import A3HandoverTracker, a3_quiet_patches
from camp_mujoco.radio.link import noise_per_re_dbm, serving_link_at_point
from camp_mujoco.robot.params import RobotParams
from camp_mujoco.scenario import Scenario, load_scenario
from camp_mujoco.sim import make_backend
from camp_mujoco.world.lidar import LidarParams

__all__ = ["CampNavEnv", "CampNavMujocoEnv", "HEADINGS_RAD", "HEADING_NAMES"]

#: Action ``a`` drives toward heading ``a * 45 deg``, counter-clockwise from east.
HEADINGS_RAD = np.arange(8) * (math.pi / 4)
HEADING_NAMES = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")
_HEADINGS = tuple(HEADINGS_RAD.tolist())

#: The radio is measured every RADIO_STRIDE control ticks (2 ticks = 40 ms at 50 Hz, a
#: typical NR L1 measurement period); the A3 time-to-trigger is counted on these samples.
RADIO_STRIDE = 2

#: Documented agreement of the two backends: the same 10 decisions from the same start end
#: within this distance [m] and heading [rad] of each other (measured: about 0.13 m and
#: under 1 degree, benchmarks/results/physics_throughput.md).
BACKEND_POSITION_TOLERANCE_M = 0.3
BACKEND_HEADING_TOLERANCE_RAD = math.radians(3.0)

#: Rounding allowance [m] of the goal pre-check (`CampNavEnv._first_goal_tick`).
_GOAL_MARGIN_M = 1e-9

_RESET_OPTIONS = {"start"}
_RSRP_OBS_RANGE_DBM = (-160.0, -30.0)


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

    ## Action Space

    ``Discrete(8)``: heading ``a * 45 deg`` counter-clockwise from east
    (0 E, 1 NE, 2 N, 3 NW, 4 W, 5 SW, 6 S, 7 SE).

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
    40 ms along the decision's path and the time each sample stands for.
    ``action_mask`` (``action_mask=True``): int8 (8,), 1 for each heading whose decision
    would not hit an obstacle the lidar sees (`camp_mujoco.envs.action_mask`); the same as
    `action_masks()`. The mask is information: a masked heading can still be stepped and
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

    ## Arguments

    | parameter | type | default | meaning |
    |---|---|---|---|
    | ``scenario`` | str or Path | ``"default"`` | shipped scenario name or TOML path |
    | ``render_mode`` | str or None | None | ``"rgb_array"`` or None |
    | ``step_length`` | float | 1.0 | target distance of one decision [m], > 0 |
    | ``reward_weights`` | RewardWeights, (3,) or dict | (1, 1, 1) | (alpha, beta, gamma) of eq. 4.2 |
    | ``reward_params`` | RewardParams or dict | defaults | constants of the reward terms |
    | ``observe_heading`` | bool | False | append the yaw to the observation |
    | ``observe_radio`` | bool | False | append the serving RSRP and cell index |
    | ``observe_scan`` | bool | False | append the lidar ranges |
    | ``lidar`` | LidarParams, dict or None | 32 beams, 360 deg, 10 m, no noise | the lidar (`camp_mujoco.world.lidar.LidarParams`) |
    | ``action_mask`` | bool | False | put ``info["action_mask"]`` in every info (`action_masks()` works either way) |
    | ``mask_margin`` | float | 0.05 | extra clearance of the mask [m], >= 0, beyond the robot radius and the beam-gap allowance (plus 3 x the range noise std) |
    | ``robot_params`` | RobotParams or None | defaults | robot limits and tracker timing |
    | ``render_view`` | str or None | ``"map"`` | ``"map"`` (top-down OpenCV view); MuJoCo env also ``"follow"``, ``"top_down"``, ``"follow+map"`` |
    | ``render_width``, ``render_height`` | int | 640, 480 | frame size [px] |

    ## Version History

    - v0: initial version; ``observe_scan``, ``lidar``, ``action_mask``, ``mask_margin``
      and `action_masks()` added as opt-in options (defaults unchanged).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1.0 / 3.0}  # one frame a decision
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
                 action_mask: bool = False, mask_margin: float = DEFAULT_MASK_MARGIN_M):
        self._init_kwargs = dict(
            scenario=scenario, render_mode=render_mode, step_length=step_length,
            reward_weights=reward_weights, reward_params=reward_params,
            observe_heading=observe_heading, observe_radio=observe_radio,
            robot_params=robot_params, render_view=render_view, render_width=render_width,
            render_height=render_height, observe_scan=observe_scan, lidar=lidar,
            action_mask=action_mask, mask_margin=mask_margin)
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

        self.backend = make_backend(self.backend_name, self.layout,
                                    base_stations=self.scenario.base_stations,
                                    radio_map=self.radio_map, params=robot_params)
        self.robot_params = self.backend.params
        self.sensing = LocalSensing(self.backend, self.lidar, HEADINGS_RAD, step_length,
                                    margin=mask_margin)
        self.metadata = dict(self.metadata,
                             render_fps=1.0 / self.robot_params.decision_duration_s)

        stations = self.scenario.base_stations
        radio = self.scenario.radio_config
        self._noise_dbm = noise_per_re_dbm(stations, radio.noise_figure_db)
        self._bandwidth_mhz = np.array([s.bandwidth_mhz for s in stations], dtype=float)
        self._handover = A3HandoverTracker(radio.hysteresis_db, radio.a3_offset_db,
                                           radio.time_to_trigger_s, len(stations))
        # (C, ny * nx): bilinear patches where, with that cell serving, the A3 entering
        # condition may hold (the complement of a3_quiet_patches)
        self._a3_loud = ~a3_quiet_patches(self.radio_map.rsrp_dbm, radio.hysteresis_db,
                                          radio.a3_offset_db)
        self.action_space = spaces.Discrete(len(HEADINGS_RAD))
        self.observation_space = self._make_observation_space()
        self._obs_low = self.observation_space.low.tolist()
        self._obs_high = self.observation_space.high.tolist()

        self._canvas = None
        self._episode: dict | None = None

    # --------------------------------------------------------------- spaces
    def _make_observation_space(self) -> spaces.Box:
        low = [0.0, 0.0]
        high = [self.layout.width, self.layout.depth]
        if self.observe_heading:
            low.append(-math.pi)
            high.append(math.pi)
        if self.observe_radio:
            low += [_RSRP_OBS_RANGE_DBM[0], 0.0]
            high += [_RSRP_OBS_RANGE_DBM[1], float(self.radio_map.n_cells - 1)]
        if self.observe_scan:
            low += [0.0] * self.lidar.beams
            high += [self.lidar.range_max] * self.lidar.beams
        return spaces.Box(np.array(low, np.float32), np.array(high, np.float32),
                          dtype=np.float32)

    # ------------------------------------------------------------------ API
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
        return self._get_obs(), self._get_info(handovers=0, terms=None)

    def _begin_episode(self, start: tuple[float, float, float]) -> None:
        pose = self.backend.reset(*start)
        self.sensing.invalidate()
        rsrp = self.radio_map.rsrp_at(np.array([pose[:2]]))[0]
        self._handover.reset(rsrp)
        self._episode = {
            "start": tuple(pose), "actions": [], "time_s": 0.0, "distance_m": 0.0,
            "rsrp": rsrp, "trail": [np.array([pose[:2]])], "return": 0.0,
            "reached": False, "collided": False,
        }

    def step(self, action):
        episode = self._episode
        if episode is None:
            raise RuntimeError("call reset() before step()")
        if isinstance(action, (bool, np.bool_)) or not 0 <= action < 8 or action != int(action):
            raise ValueError(f"action must be an int in [0, 7], got {action!r}")
        if episode["reached"] or episode["collided"]:
            raise RuntimeError("the episode has terminated; call reset()")
        action = int(action)
        episode["actions"].append(action)
        goal = self.layout.goal
        x0, y0, _ = self.backend.pose
        d_before = math.hypot(goal.x - x0, goal.y - y0)

        result = self.backend.step_decision(_HEADINGS[action], self.step_length)
        self.sensing.invalidate()
        path, times = result.positions, result.times
        distance = result.distance_m
        hit, d_hit = self._first_goal_tick(path, d_before, distance)
        reached = hit is not None
        collided = result.collided and not reached
        if reached:  # the episode ends at the first tick inside the goal
            path, times = path[: hit + 1], times[: hit + 1]
            steps = np.diff(np.vstack([[x0, y0], path]), axis=0)
            distance = float(np.hypot(steps[:, 0], steps[:, 1]).sum())
            d_after = d_hit
        else:
            d_after = math.hypot(goal.x - result.pose[0], goal.y - result.pose[1])

        handovers, path_rsrp, path_dt, rsrp = self._radio_along(path, times,
                                                                (x0, y0, distance))
        mean_rsrp = float(path_rsrp.sum()) / len(path_rsrp)
        terms = reward_terms(distance_before=d_before, distance_after=d_after,
                             step_length=self.step_length, reached_goal=reached,
                             collided=collided, mean_rsrp_dbm=mean_rsrp, handovers=handovers,
                             params=self.reward_params)
        reward = combine(terms, self.reward_weights)

        episode["distance_m"] += distance
        episode["time_s"] = float(times[-1])
        episode["rsrp"] = rsrp
        episode["trail"].append(path)
        episode["return"] += reward
        episode["reached"], episode["collided"] = reached, collided
        obs = self._get_obs()
        info = self._get_info(handovers=handovers, terms=terms)
        info["path_serving_rsrp_dbm"] = path_rsrp
        info["path_dt_s"] = path_dt
        return obs, reward, reached or collided, False, info

    def _first_goal_tick(self, path: np.ndarray, d_before: float, length: float
                         ) -> tuple[int | None, float]:
        """Index of the first tick of ``path`` (T, 2) [m] within the goal tolerance and its
        distance to the goal [m], or (None, nan).

        ``d_before`` is the start's distance to the goal and ``length`` the decision's path
        length [m]: no tick is farther than ``length`` from the start, so when
        ``d_before - length`` clears the tolerance (the common case) no tick is checked."""
        goal = self.layout.goal
        if d_before - length > goal.tolerance + _GOAL_MARGIN_M:
            return None, math.nan
        to_goal = np.hypot(path[:, 0] - goal.x, path[:, 1] - goal.y)
        hits = np.flatnonzero(to_goal <= goal.tolerance)
        if not hits.size:
            return None, math.nan
        return int(hits[0]), float(to_goal[hits[0]])

    def _radio_along(self, path: np.ndarray, times: np.ndarray,
                     within: tuple[float, float, float]
                     ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """Measure the radio every `RADIO_STRIDE` control ticks along ``path`` (T, 2) at
        ``times`` (T,) [s] (always including the last tick) and run the A3 rule on it.
        ``within`` = (x, y, r) [m]: every tick is within r of (x, y).

        Returns (handovers, serving RSRP at each sample (S,) [dBm], the time each sample
        stands for (S,) [s], RSRP of every cell (C,) at the end [dBm])."""
        first = (len(path) - 1) % RADIO_STRIDE
        sample_times = times[first::RADIO_STRIDE]
        dt = sample_times.copy()
        dt[1:] -= sample_times[:-1]
        dt[0] -= self._episode["time_s"]
        samples = path.T[:, first::RADIO_STRIDE]  # (2, S)
        if len(dt) > 1:
            rsrp_t, patch = self.radio_map.rsrp_along(samples, within)  # (C, S), (S,)
            serving = self._handover.serving
            if not np.count_nonzero(self._a3_loud[serving].take(patch)):
                # no neighbour can meet the A3 entering condition on this path: every
                # timer resets, nothing else happens (exactly what update_path would do)
                self._handover.skip_quiet()
                return 0, rsrp_t[serving], dt, rsrp_t[:, -1]
            rsrp = rsrp_t.T
        else:
            rsrp = self.radio_map.rsrp_at(samples.T)  # one sample: the scalar lookup
        handovers, serving = self._handover.update_path(rsrp, dt)
        if handovers:
            path_rsrp = rsrp[np.arange(len(dt)), serving]
        else:
            path_rsrp = rsrp[:, serving[0]]
        return handovers, path_rsrp, dt, rsrp[-1]

    # --------------------------------------------------------- obs and info
    def _get_obs(self) -> np.ndarray:
        x, y, yaw = self.backend.pose
        obs = [x, y]
        if self.observe_heading:
            obs.append(yaw)
        if self.observe_radio:
            serving = self._handover.serving
            obs += [float(self._episode["rsrp"][serving]), float(serving)]
        low, high = self._obs_low, self._obs_high
        out = np.array([min(max(v, lo), hi) for v, lo, hi in zip(obs, low, high)],
                       dtype=np.float32)
        if self.observe_scan:  # the ranges are within [0, range_max] already
            out = np.concatenate([out, self.sensing.scan(self.np_random, copy=False)],
                                 dtype=np.float32)
        return out

    def _get_info(self, handovers: int, terms: dict | None) -> dict:
        episode = self._episode
        serving = self._handover.serving
        rsrp = episode["rsrp"]
        sinr_db, rate = serving_link_at_point(rsrp, serving, self._noise_dbm,
                                              self._bandwidth_mhz)
        x, y, yaw = self.backend.pose
        goal = self.layout.goal
        info = {
            "rsrp_dbm": rsrp.copy(),
            "serving_cell": int(serving),
            "serving_cell_name": self.radio_map.cell_names[serving],
            "serving_rsrp_dbm": float(rsrp[serving]),
            "handover": handovers > 0,
            "handovers": int(handovers),
            "handover_count": int(self._handover.n_handovers),
            "sinr_db": sinr_db,
            "throughput_mbps": rate,
            "distance_m": float(episode["distance_m"]),
            "goal_distance_m": float(math.hypot(goal.x - x, goal.y - y)),
            "collided": bool(episode["collided"]),
            "is_success": bool(episode["reached"]),
            "time_s": float(episode["time_s"]),
            "pose": (float(x), float(y), float(yaw)),
        }
        if self.emit_action_mask:
            info["action_mask"] = self.sensing.mask(self.np_random)
        if terms is not None:
            info["reward_delay"] = terms["delay"]
            info["reward_signal"] = terms["signal"]
            info["reward_handover"] = terms["handover"]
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

        return render_frame(self)

    def close(self):
        if getattr(self, "backend", None) is not None:
            self.backend.close()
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
