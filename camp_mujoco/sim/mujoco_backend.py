"""MuJoCo backend: the Husky model in the generated warehouse, driven by the shared tracker.

Physics: ``implicitfast`` integrator, timestep ``params.physics_timestep`` (0.002 s),
elliptic friction cones; the tracker runs at ``params.control_rate_hz`` (50 Hz), i.e.
``params.substeps`` (10) ``mj_step`` calls per control tick, one decision = 500 physics
steps by default.

Per control tick: read the gyro (yaw rate) and the four wheel encoders, update the
odometry (encoder distance + gyro heading, trapezoidal integration at the tick rate), run
the tracker on the odometry heading / gyro rate / encoder distance (the heading loop is
closed on the gyro, not on ground truth), set the four wheel velocity actuators, step.
Collision: after each tick, any contact between a robot geom and a wall / shelf / outer
wall geom ends the decision; the robot is then brought to rest (velocities zeroed) where
it touched, and the tracker is reset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

import mujoco

from camp_mujoco.robot.params import RobotConfigError
from camp_mujoco.robot.tracker import wrap_angle
from camp_mujoco.sim.base import Backend, DecisionResult
from camp_mujoco.sim.scene import build_scene

__all__ = ["MujocoBackend", "CAMERAS"]

CAMERAS = ("follow", "top_down", "overview")
_WHEELS = ("left_front_wheel", "left_rear_wheel", "right_front_wheel", "right_rear_wheel")


def _yaw_of_quat(q: np.ndarray) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class MujocoBackend(Backend):
    """Husky physics. Options (keyword): ``shadows=False``, ``msaa=0``, ``skybox=False``
    (render quality), ``floor_image`` (explicit floor texture), ``check_warnings=True``
    (raise if MuJoCo reports a warning during a decision)."""

    name = "mujoco"

    def __init__(self, layout, params=None, seed=None, *, base_stations: Sequence = (),
                 radio_map=None, floor_image=None, shadows: bool = False, msaa: int = 0,
                 skybox: bool = False, check_warnings: bool = True) -> None:
        super().__init__(layout, params, seed)
        self._shadows, self._skybox = bool(shadows), bool(skybox)
        self.check_warnings = check_warnings
        self.xml, self._assets = build_scene(layout, base_stations, radio_map,
                                             floor_image=floor_image, shadows=shadows,
                                             msaa=msaa)
        self.model = m = mujoco.MjModel.from_xml_string(self.xml, self._assets)
        self._apply_params(m)
        self.data = mujoco.MjData(m)
        self._root_qpos = m.jnt_qposadr[m.joint("root").id]
        self._root_qvel = m.jnt_dofadr[m.joint("root").id]
        self._act = np.array([m.actuator(n).id for n in _WHEELS])
        self._gyro = m.sensor_adr[m.sensor("imu_gyro").id] + 2  # z component
        self._enc = np.array([m.sensor_adr[m.sensor(f"{n}_encoder").id] for n in _WHEELS])
        self._hit = m.sensor_adr[m.sensor("obstacle_contact").id]
        self._chassis = m.body("chassis").id
        robot_bodies = {self._chassis} | {m.body(n).id for n in _WHEELS}
        self._obstacle = m.geom_bodyid == m.body("obstacles").id
        self._robot_geom = np.isin(m.geom_bodyid, list(robot_bodies))
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self.odometry_pose: tuple[float, float, float] | None = None
        #: set to a list to record the (left, right) wheel commands of every tick
        self.ctrl_log: list | None = None

    def _apply_params(self, m) -> None:
        """Timing, solver and wheel-speed limit come from `RobotParams`; geometry and mass
        come from robot.xml and must agree with the params (else `RobotConfigError`)."""
        p = self.params
        lf, rf = m.body("left_front_wheel"), m.body("right_front_wheel")
        lr = m.body("left_rear_wheel")
        checks = {
            "wheel_radius": float(m.geom("left_front_wheel_collision").size[0]),
            "track": float(lf.pos[1] - rf.pos[1]),
            "wheelbase": float(lf.pos[0] - lr.pos[0]),
            "mass": float(m.body_subtreemass[m.body("chassis").id]),
        }
        for name, model_value in checks.items():
            if abs(getattr(p, name) - model_value) > 1e-3 * max(1.0, model_value):
                raise RobotConfigError(
                    f"RobotParams.{name}={getattr(p, name)!r} does not match robot.xml "
                    f"({model_value:.6g}); edit the MJCF to change the robot's geometry")
        m.opt.timestep = p.physics_timestep
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        m.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        lim = p.max_wheel_speed
        m.actuator_ctrlrange[:] = (-lim, lim)

    # ------------------------------------------------------------ reset
    def _reset(self, x, y, yaw) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        d.ctrl[:] = 0.0
        d.act[:] = 0.0
        a = self._root_qpos
        d.qpos[a:a + 2] = (x, y)
        d.qpos[a + 3:a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        # Settle the suspension-free chassis on its wheels for 0.1 s (the clock restarts).
        mujoco.mj_step(m, d, 50)
        d.qvel[:] = 0.0
        d.qpos[a:a + 2] = (x, y)
        d.qpos[a + 3:a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        d.time = 0.0
        d.warning.number[:] = 0
        mujoco.mj_forward(m, d)
        self._odo = [x, y, yaw]
        self._enc_prev = d.sensordata[self._enc].copy()
        self._gyro_prev = float(d.sensordata[self._gyro])
        self._v_meas = 0.0
        self.odometry_pose = (x, y, yaw)

    # ---------------------------------------------------------- decision
    def _in_contact(self) -> bool:
        """Any robot geom touching a wall or shelf (the scene's contact sensor)."""
        return self.data.sensordata[self._hit] > 0.0

    def obstacle_contacts(self) -> list[tuple[str, str]]:
        """(robot geom, obstacle geom) names of the current robot-obstacle contacts."""
        m, d = self.model, self.data
        out = []
        for g1, g2 in d.contact.geom[: d.ncon]:
            for a, b in ((g1, g2), (g2, g1)):
                if self._robot_geom[a] and self._obstacle[b]:
                    out.append((m.geom(a).name, m.geom(b).name))
        return out

    def _run_decision(self, heading: float, step: float) -> DecisionResult:
        p = self.params
        self.tracker.start_decision(heading, step, self._v_meas, self._gyro_prev)
        m, d = self.model, self.data
        n, dt, sub = p.ticks_per_decision, p.control_dt, p.substeps
        r = p.wheel_radius
        duration = p.decision_duration_s
        tick = self.tracker.tick
        a, av = self._root_qpos, self._root_qvel
        gyro_i, enc_i, act, hit_i = self._gyro, self._enc, self._act, self._hit
        ox, oy, oyaw = self._odo
        enc_prev, g_prev = self._enc_prev, self._gyro_prev
        qpos, qvel, sens, ctrl = d.qpos, d.qvel, d.sensordata, d.ctrl
        out = np.empty((n, 7))
        log = self.ctrl_log
        hook, every = self._tick_hook, self._tick_every
        tick0, t0 = self.ticks, self.time
        dist = 0.0
        collided = False
        k = 0
        for k in range(n):
            cmd = tick(oyaw, g_prev, dist, duration - k * dt)
            wl, wr = cmd.wheel_left, cmd.wheel_right
            ctrl[act[0]] = wl
            ctrl[act[1]] = wl
            ctrl[act[2]] = wr
            ctrl[act[3]] = wr
            if log is not None:
                log.append((wl, wr))
            mujoco.mj_step(m, d, sub)
            g = sens[gyro_i]
            enc = sens[enc_i]
            ds = r * 0.25 * float((enc - enc_prev).sum())
            dyaw = 0.5 * (g + g_prev) * dt
            h = oyaw + 0.5 * dyaw
            ox += ds * math.cos(h)
            oy += ds * math.sin(h)
            oyaw += dyaw
            dist += abs(ds)
            enc_prev, g_prev = enc, g
            yaw = _yaw_of_quat(qpos[a + 3:a + 7])
            c, s = math.cos(yaw), math.sin(yaw)
            vx, vy = qvel[av], qvel[av + 1]
            out[k] = (qpos[a], qpos[a + 1], yaw, c * vx + s * vy, qvel[av + 5],
                      cmd.v_ref, cmd.omega_ref)
            if hook is not None and (tick0 + k + 1) % every == 0:
                # the same floats as the result's times / positions / yaws below
                hook(tick0 + k + 1, t0 + dt * (k + 1), (float(out[k, 0]), float(out[k, 1]),
                                                        float(out[k, 2])))
            if sens[hit_i] > 0.0:
                collided = True
                break
        T = k + 1
        out = out[:T]
        if collided:
            qvel[:] = 0.0
            ctrl[:] = 0.0
            d.act[:] = 0.0  # wheel command filters
            mujoco.mj_forward(m, d)
            self.tracker.reset()
            self._gyro_prev = 0.0
            self._v_meas = 0.0
            out[-1, 3:5] = 0.0
        else:
            self._gyro_prev = g_prev
            self._v_meas = ds / dt
        if self.check_warnings:
            self._raise_on_warning()
        if not np.isfinite(out).all():
            raise FloatingPointError("MuJoCo state became non-finite during a decision")
        self._enc_prev = np.array(enc_prev)
        oyaw = wrap_angle(oyaw)
        self._odo = [ox, oy, oyaw]
        self.odometry_pose = (ox, oy, oyaw)
        t = self.time + dt * np.arange(1, T + 1)
        self.time += dt * T
        self.ticks += T
        prev = np.vstack([[self._pose[0], self._pose[1]], out[:, :2]])
        last = out[-1]
        return DecisionResult(
            pose=(float(last[0]), float(last[1]), float(last[2])),
            positions=out[:, :2].copy(), yaws=out[:, 2].copy(), times=t,
            speeds=out[:, 3].copy(), yaw_rates=out[:, 4].copy(),
            duration_s=dt * T if collided else duration,
            distance_m=float(np.linalg.norm(np.diff(prev, axis=0), axis=1).sum()),
            collided=collided, odometry_pose=(ox, oy, oyaw),
            v_ref=out[:, 5].copy(), omega_ref=out[:, 6].copy())

    def warnings(self) -> dict[str, int]:
        """MuJoCo warning counters that are non-zero since the last reset."""
        out = {}
        for name, w in mujoco.mjtWarning.__members__.items():
            if name == "mjNWARNING":
                continue
            c = int(self.data.warning[int(w)].number)
            if c:
                out[name] = c
        return out

    def _raise_on_warning(self) -> None:
        w = self.warnings()
        if w:
            raise RuntimeError(f"MuJoCo warnings during the decision: {w}")

    # ----------------------------------------------------------- render
    def render(self, camera: str = "follow", width: int = 640, height: int = 480) -> np.ndarray:
        """Off-screen RGB image (height, width, 3) uint8 from a named camera
        (``follow``, ``top_down`` on the robot, ``overview`` of the hall)."""
        if camera not in CAMERAS:
            raise ValueError(f"camera must be one of {CAMERAS}, got {camera!r}")
        key = (int(height), int(width))
        r = self._renderers.get(key)
        if r is None:
            r = mujoco.Renderer(self.model, key[0], key[1])
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self._shadows
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = self._skybox
            r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            self._renderers[key] = r
        self._sync_render_state()
        r.update_scene(self.data, camera=camera)
        return r.render()

    def _sync_render_state(self) -> None:
        """Bring the body, geom and camera poses of ``data`` to its current ``qpos``:
        ``mj_step`` leaves them one physics step (2 ms) old, and the cameras track the
        chassis's centre of mass. Only derived quantities are written, each of which the
        next ``mj_step`` recomputes from ``qpos`` before use (the solver's warm start and
        ``qacc`` are untouched), so rendering never changes the trajectory (tested bit for
        bit); the lidar does the same (``mj_kinematics``)."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)

    def save_png(self, path, camera: str = "follow", width: int = 640, height: int = 480
                 ) -> np.ndarray:
        """Render a camera and write it as PNG; returns the RGB image."""
        import cv2

        img = self.render(camera, width, height)
        if not cv2.imwrite(str(path), np.ascontiguousarray(img[:, :, ::-1])):
            raise OSError(f"could not write {path}")
        return img

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()
        super().close()
