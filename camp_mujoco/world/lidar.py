"""A planar 2-D lidar on the warehouse layout: beam geometry, exact ray casts, noise.

The lidar sits on the robot at a mount height (`LidarParams.height`, metres above the
floor) and casts ``beams`` horizontal rays spread over a field of view ``fov`` [rad],
counter-clockwise from the robot's forward axis (``beam_angles``). A ray stops at the first
surface it meets: an outer wall of the hall (the hall is ``[0, width] x [0, depth]``) or the
side of an obstacle box taller than the mount height (a lower box is passed over, as a real
planar lidar would). Ranges are in metres, capped at ``range_max`` (a ray that meets nothing
within ``range_max`` reads ``range_max``).

`cast_rays` is exact (the 2-D slab method against every box, vectorised over poses x beams
x boxes); it is the kinematic backend's lidar. The MuJoCo backend casts the same rays with
``mj_multiRay`` from the ``lidar`` site of the Husky model (`camp_mujoco.sim.lidar`). Both
return the noise-free ranges; `add_noise` adds zero-mean Gaussian range noise from a given
generator (environments pass their seeded ``np_random``), clipped to ``[0, range_max]``.

Shapes: ``poses`` (N, 3) rows (x [m], y [m], yaw [rad]) or one (3,) pose; ranges (N, B) or
(B,) float64 [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camp_mujoco.world.layout import Layout

__all__ = ["LidarParams", "beam_angles", "cast_rays", "add_noise", "LIDAR_MOUNT_HEIGHT_M"]

#: Height [m] of the Husky's ``lidar`` site above the floor at rest (models/husky/robot.xml:
#: chassis origin 0.1651 m + site offset 0.26 m), rounded to the millimetre.
LIDAR_MOUNT_HEIGHT_M = 0.425

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class LidarParams:
    """Configuration of the simulated planar lidar.

    Attributes:
        beams: number of rays, >= 1.
        range_max: maximum range [m], finite and > 0; beyond it a ray reads ``range_max``.
        fov: field of view [rad], in (0, 2 pi]. A full circle (2 pi) spaces the beams
            ``2 pi / beams`` apart starting at the forward axis; a narrower fan spreads them
            evenly from ``-fov / 2`` to ``+fov / 2`` (one beam: straight ahead).
        noise_std: standard deviation of the additive Gaussian range noise [m], finite
            and >= 0 (0: exact ranges).
        height: mount height above the floor [m], finite and >= 0; boxes not taller than
            this are not seen (kinematic cast; MuJoCo uses the site's real height).

    Raises ``ValueError`` naming the argument and the value when one is out of range.
    """

    beams: int = 32
    range_max: float = 10.0
    fov: float = _TWO_PI
    noise_std: float = 0.0
    height: float = LIDAR_MOUNT_HEIGHT_M

    def __post_init__(self) -> None:
        b = self.beams
        if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or b < 1:
            raise ValueError(f"lidar beams must be an integer >= 1, got {b!r}")
        object.__setattr__(self, "beams", int(b))
        for name, low, open_low in (("range_max", 0.0, True), ("noise_std", 0.0, False),
                                    ("height", 0.0, False), ("fov", 0.0, True)):
            value = getattr(self, name)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"lidar {name} must be a number, got {value!r}") from None
            bad = not math.isfinite(v) or (v <= low if open_low else v < low)
            if bad:
                rel = ">" if open_low else ">="
                raise ValueError(f"lidar {name} must be a finite number {rel} {low:g}, "
                                 f"got {value!r}")
            object.__setattr__(self, name, v)
        if self.fov > _TWO_PI + 1e-12:
            raise ValueError(f"lidar fov must be in (0, 2 pi] rad, got {self.fov!r}")

    @classmethod
    def from_value(cls, value) -> LidarParams:
        """A `LidarParams` from itself, a dict of its fields (unknown keys are a
        ``ValueError`` naming them) or None (the defaults)."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, dict):
            unknown = set(value) - set(cls.__dataclass_fields__)
            if unknown:
                raise ValueError(f"unknown lidar keys {sorted(unknown)}; allowed: "
                                 f"{sorted(cls.__dataclass_fields__)}")
            return cls(**value)
        raise ValueError(f"lidar must be a LidarParams, a dict or None, got {value!r}")


def beam_angles(params: LidarParams) -> np.ndarray:
    """Beam directions relative to the robot's forward axis, (B,) [rad], counter-clockwise."""
    b = params.beams
    if params.fov >= _TWO_PI - 1e-12:
        return np.arange(b) * (_TWO_PI / b)
    if b == 1:
        return np.zeros(1)
    return np.linspace(-0.5 * params.fov, 0.5 * params.fov, b)


def cast_rays(layout: Layout, poses, params: LidarParams,
              angles: np.ndarray | None = None) -> np.ndarray:
    """Exact noise-free ranges of the lidar at ``poses`` in ``layout``.

    Args:
        layout: the hall and its obstacles.
        poses: (N, 3) or (3,) lidar poses (x [m], y [m], yaw [rad]); the lidar is at the
            robot centre, beam ``i`` points at ``yaw + angles[i]``.
        params: the lidar (``range_max``, ``height``, beam layout).
        angles: (B,) beam angles [rad] relative to the yaw (default `beam_angles`).

    Returns:
        (N, B) ranges [m] (or (B,) for one pose) in ``[0, range_max]``: the distance to
        the first wall or box side (taller than ``params.height``) along each beam; 0 when
        the lidar itself is inside a box or outside the hall.
    """
    poses = np.asarray(poses, dtype=float)
    single = poses.ndim == 1
    poses = np.atleast_2d(poses)
    if poses.shape[-1] != 3:
        raise ValueError(f"poses must be (N, 3) or (3,) (x, y, yaw), got shape {poses.shape}")
    a = beam_angles(params) if angles is None else np.asarray(angles, dtype=float).ravel()
    x, y = poses[:, 0:1], poses[:, 1:2]  # (N, 1)
    theta = poses[:, 2:3] + a[None, :]  # (N, B)
    dx, dy = np.cos(theta), np.sin(theta)
    # exact zero components: the slab test below treats them as parallel
    dx[np.abs(dx) < 1e-15] = 0.0
    dy[np.abs(dy) < 1e-15] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ix, iy = 1.0 / dx, 1.0 / dy  # +-inf where parallel
        # the hall: leave [0, W] x [0, D] (the origin is inside)
        tx = np.where(dx > 0, (layout.width - x) * ix, np.where(dx < 0, -x * ix, np.inf))
        ty = np.where(dy > 0, (layout.depth - y) * iy, np.where(dy < 0, -y * iy, np.inf))
    ranges = np.minimum(tx, ty)
    inside_hall = (x >= 0) & (x <= layout.width) & (y >= 0) & (y <= layout.depth)
    ranges = np.where(inside_hall, ranges, 0.0)
    boxes = [(b.xmin, b.ymin, b.xmax, b.ymax) for b in layout.obstacles
             if b.height > params.height]
    if boxes:
        bx = np.asarray(boxes, dtype=float)  # (M, 4)
        X, Y = x[..., None], y[..., None]  # (N, 1, 1)
        DX, DY = dx[..., None], dy[..., None]  # (N, B, 1)
        IX, IY = ix[..., None], iy[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            t1x, t2x = (bx[:, 0] - X) * IX, (bx[:, 2] - X) * IX  # (N, B, M)
            t1y, t2y = (bx[:, 1] - Y) * IY, (bx[:, 3] - Y) * IY
        # parallel to a slab: inside it for all t (-inf, inf) or never (inf, -inf)
        in_x = (X > bx[:, 0]) & (X < bx[:, 2])
        in_y = (Y > bx[:, 1]) & (Y < bx[:, 3])
        lox = np.where(DX == 0, np.where(in_x, -np.inf, np.inf), np.minimum(t1x, t2x))
        hix = np.where(DX == 0, np.where(in_x, np.inf, -np.inf), np.maximum(t1x, t2x))
        loy = np.where(DY == 0, np.where(in_y, -np.inf, np.inf), np.minimum(t1y, t2y))
        hiy = np.where(DY == 0, np.where(in_y, np.inf, -np.inf), np.maximum(t1y, t2y))
        t_in = np.maximum(lox, loy)
        t_out = np.minimum(hix, hiy)
        hit = (t_out >= t_in) & (t_out >= 0)
        t_hit = np.where(hit, np.maximum(t_in, 0.0), np.inf).min(axis=-1)  # (N, B)
        ranges = np.minimum(ranges, t_hit)
    ranges = np.clip(ranges, 0.0, params.range_max)
    return ranges[0] if single else ranges


def add_noise(ranges: np.ndarray, params: LidarParams, rng: np.random.Generator) -> np.ndarray:
    """``ranges`` plus N(0, ``params.noise_std``^2) noise drawn from ``rng``, clipped to
    ``[0, range_max]`` (a new array, ``ranges`` unchanged; with a zero std no draw is made
    and ``ranges`` itself is returned)."""
    ranges = np.asarray(ranges, dtype=float)
    if params.noise_std == 0.0:
        return ranges
    noisy = ranges + rng.normal(0.0, params.noise_std, size=ranges.shape)
    return np.clip(noisy, 0.0, params.range_max)
