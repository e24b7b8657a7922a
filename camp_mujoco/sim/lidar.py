"""The planar lidar on both backends.

``make_lidar(backend, params)`` returns a `Lidar` whose ``scan()`` reads the noise-free
ranges (B,) [m] at the backend's current pose, beam ``i`` at ``beam_angles(params)[i]``
counter-clockwise from the robot's forward axis (`camp_mujoco.world.lidar`):

- `KinematicLidar`: exact ray casts on the layout from the ground-truth pose, in the
  horizontal plane at the mount height ``params.height`` (the geometry of `cast_rays`,
  evaluated by MuJoCo's ray engine on a static model of the layout's boxes).
- `MujocoLidar`: ``mujoco.mj_multiRay`` from the Husky's ``lidar`` site (models/husky/
  robot.xml) along the beam directions expressed in the site frame, so the rays tilt with
  the chassis like a real lidar's. The rays see geom group 0 only, which in the generated
  warehouse holds exactly the walls and shelves (`camp_mujoco.sim.scene`); the floor,
  base-station markers and the robot's own geoms are not hit. A ray that meets nothing
  within ``range_max`` reads ``range_max``.

Noise is added by the caller (`camp_mujoco.world.lidar.add_noise`) from its seeded
generator, so both backends are deterministic and reproducible.
"""

from __future__ import annotations

import math

import numpy as np

from camp_mujoco.world.lidar import LidarParams, beam_angles

__all__ = ["Lidar", "KinematicLidar", "MujocoLidar", "make_lidar"]


class Lidar:
    """A lidar attached to a backend; ``scan()`` -> (B,) noise-free ranges [m]."""

    def __init__(self, backend, params: LidarParams) -> None:
        self.backend = backend
        self.params = LidarParams.from_value(params)
        self.angles = beam_angles(self.params)  #: (B,) [rad] relative to the forward axis

    def scan(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


class KinematicLidar(Lidar):
    """Exact ray casts on the backend's layout from its ground-truth pose.

    The layout's hall walls and its boxes taller than the mount height are compiled once
    into a static MuJoCo model of boxes alone (no robot, nothing moves), and each scan is
    one ``mj_multiRay`` from (x, y, height) along the horizontal beam directions: the same
    geometry as `cast_rays` (agreement ~1e-14 m, tested), ~6x cheaper for one pose
    (``benchmarks/results/lidar_throughput.md``). `cast_rays` stays the vectorised
    reference for many poses at once."""

    def __init__(self, backend, params: LidarParams) -> None:
        super().__init__(backend, params)
        import mujoco

        self._mj = mujoco
        self._model = mujoco.MjModel.from_xml_string(_static_boxes_xml(backend.layout,
                                                                       self.params.height))
        self._data = mujoco.MjData(self._model)
        mujoco.mj_forward(self._model, self._data)
        a = self.angles
        self._dirs = np.stack([np.cos(a), np.sin(a)], axis=1)  # (B, 2)
        b = self.params.beams
        self._vec = np.zeros((b, 3))
        self._flat = self._vec.reshape(-1)  # a view: mj_multiRay reads the rays from it
        self._pnt = np.array([0.0, 0.0, self.params.height])
        self._geomid = np.empty(b, dtype=np.int32)
        self._dist = np.empty(b, dtype=np.float64)

    def scan(self) -> np.ndarray:
        x, y, yaw = self.backend.pose
        c, s = math.cos(yaw), math.sin(yaw)
        # (B, 2) body-frame unit vectors rotated by the yaw into the (B, 3) ray buffer
        np.matmul(self._dirs, ((c, s, 0.0), (-s, c, 0.0)), out=self._vec)
        self._pnt[0], self._pnt[1] = x, y
        rmax = self.params.range_max
        self._mj.mj_multiRay(self._model, self._data, self._pnt, self._flat, None, 1, -1,
                             self._geomid, self._dist, None, self.params.beams, rmax)
        # a ray that meets nothing reports geom -1; the cutoff only prunes far geoms, so
        # hits beyond range_max are capped here
        dist = np.where(self._geomid < 0, rmax, self._dist)
        np.minimum(dist, rmax, out=dist)
        layout = self.backend.layout
        if not (0.0 <= x <= layout.width and 0.0 <= y <= layout.depth):
            dist[:] = 0.0  # outside the hall, as cast_rays
        return dist


def _static_boxes_xml(layout, height: float) -> str:
    """MJCF of the hall's four outer walls (0.2 m thick, outside [0, W] x [0, D]) and every
    box taller than ``height`` [m], all static world geoms."""
    import xml.etree.ElementTree as ET

    root = ET.Element("mujoco", model="lidar_layout")
    wb = ET.SubElement(root, "worldbody")
    W, D, t = float(layout.width), float(layout.depth), 0.2
    h = max(float(layout.wall_height), height + 1.0)
    boxes = [(W / 2, -t / 2, W / 2 + t, t / 2, h), (W / 2, D + t / 2, W / 2 + t, t / 2, h),
             (-t / 2, D / 2, t / 2, D / 2 + t, h), (W + t / 2, D / 2, t / 2, D / 2 + t, h)]
    boxes += [((b.xmin + b.xmax) / 2, (b.ymin + b.ymax) / 2, (b.xmax - b.xmin) / 2,
               (b.ymax - b.ymin) / 2, b.height) for b in layout.obstacles if b.height > height]
    for cx, cy, sx, sy, hz in boxes:
        ET.SubElement(wb, "geom", type="box", pos=f"{cx!r} {cy!r} {hz / 2!r}",
                      size=f"{sx!r} {sy!r} {hz / 2!r}")
    return ET.tostring(root, encoding="unicode")


class MujocoLidar(Lidar):
    """``mj_multiRay`` from the ``lidar`` site of the MuJoCo model, against geom group 0."""

    def __init__(self, backend, params: LidarParams) -> None:
        super().__init__(backend, params)
        import mujoco

        self._mj = mujoco
        m = backend.model
        self._site = m.site("lidar").id
        a = self.angles
        self._local = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)  # (B, 3)
        self._group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
        b = self.params.beams
        self._geomid = np.empty(b, dtype=np.int32)
        self._dist = np.empty(b, dtype=np.float64)

    def scan(self) -> np.ndarray:
        mj, m, d = self._mj, self.backend.model, self.backend.data
        mj.mj_kinematics(m, d)  # site pose of the current qpos (mj_step leaves it one step old)
        origin = d.site_xpos[self._site].copy()
        rot = d.site_xmat[self._site].reshape(3, 3)
        vec = np.ascontiguousarray((self._local @ rot.T).ravel())
        rmax = self.params.range_max
        mj.mj_multiRay(m, d, origin, vec, self._group, 1, -1, self._geomid, self._dist, None,
                       self.params.beams, rmax)
        dist = self._dist.copy()
        dist[(self._geomid < 0) | (dist < 0)] = rmax
        return np.minimum(dist, rmax)


def make_lidar(backend, params: LidarParams | dict | None = None) -> Lidar:
    """The lidar of ``backend`` (``backend.name`` ``"kinematic"`` or ``"mujoco"``)."""
    params = LidarParams.from_value(params)
    if backend.name == "kinematic":
        return KinematicLidar(backend, params)
    if backend.name == "mujoco":
        return MujocoLidar(backend, params)
    raise ValueError(f"no lidar for backend {backend.name!r}; use 'kinematic' or 'mujoco'")
