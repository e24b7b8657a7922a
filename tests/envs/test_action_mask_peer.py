"""Peer check of `ActionMasker.clearances` against a straightforward reference.

The reference below is the first implementation of the mask (one unique-key pass over
every (heading, cell) pair, the segment formula for every segment, no caches), kept here
as the specification the optimised code must reproduce bit for bit: the same clearances
(not merely the same signs) on random and visited poses of every shipped scenario, with
exact and noisy ranges, a full-circle and a 270 deg lidar, with and without the grid check.
"""

import math

import gymnasium as gym
import numpy as np
import pytest

import camp_mujoco  # noqa: F401
from camp_mujoco.envs.action_mask import ActionMasker
from camp_mujoco.scenario import list_scenarios, load_scenario
from camp_mujoco.world.lidar import LidarParams, add_noise, beam_angles, cast_rays

_STRIDE, _CREEP_M = 5, 0.02


def _ref_distance(points, a, b, per_segment=False):
    if len(a) == 0:
        return np.full((len(points), 0) if per_segment else len(points), np.inf)
    ux, uy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    den = ux * ux + uy * uy
    inv = np.divide(1.0, den, out=np.zeros_like(den), where=den > 0)
    px = points[:, 0:1] - a[:, 0]
    py = points[:, 1:2] - a[:, 1]
    t = (px * ux + py * uy) * inv
    np.clip(t, 0.0, 1.0, out=t)
    px -= t * ux
    py -= t * uy
    sq = px * px + py * py
    return np.sqrt(sq if per_segment else sq.min(axis=1))


def _ref_segments(origin, yaw, ranges, angles, range_max, link_m, closed):
    theta = yaw + angles
    pts = np.asarray(origin, float)[:2] + ranges[:, None] * np.stack(
        [np.cos(theta), np.sin(theta)], axis=1)
    hit = ranges < range_max
    if closed:
        nxt = np.roll(np.arange(len(ranges)), -1)
        if len(ranges) < 2:
            nxt = nxt[:0]
        first = np.arange(len(nxt))
    else:
        first = np.arange(len(ranges) - 1)
        nxt = first + 1
    link = hit[first] & hit[nxt]
    link &= np.hypot(*(pts[nxt] - pts[first]).T) <= link_m
    return (np.concatenate([pts[hit], pts[first[link]]]),
            np.concatenate([pts[hit], pts[nxt[link]]]))


def _ref_paths(m: ActionMasker, pose):
    from camp_mujoco.sim.kinematic import BIN_RAD, TABLE_HALF_BINS, table_pair

    x0, y0, yaw0 = (float(v) for v in pose)
    e0 = (m.headings - yaw0 + math.pi) % (2 * math.pi) - math.pi
    u = e0 / BIN_RAD
    k = np.minimum(np.floor(u), TABLE_HALF_BINS - 1).astype(int)
    f = (u - k)[:, None, None]
    p = np.stack([np.stack([pair[0:2], pair[8:10]]) for pair in
                  (table_pair(m.robot_params, m.step_length, m.lags[0], m.lags[1], int(kk))
                   for kk in k)])
    body = p[:, 0] + f * p[:, 1]
    c, s = math.cos(yaw0), math.sin(yaw0)
    out = np.empty((len(k), body.shape[2], 2))
    out[..., 0] = x0 + c * body[:, 0] - s * body[:, 1]
    out[..., 1] = y0 + s * body[:, 0] + c * body[:, 1]
    return out


def reference_clearances(m: ActionMasker, pose, ranges) -> np.ndarray:
    x0, y0, yaw0 = (float(v) for v in pose)
    a, b = _ref_segments((x0, y0), yaw0, np.asarray(ranges, float), beam_angles(m.lidar),
                         m.lidar.range_max, m.link_m, m.lidar.fov >= 2 * math.pi - 1e-12)
    need = m.robot_radius + m.margin + m.beam_gap_allowance
    paths = _ref_paths(m, pose)
    n_a = paths.shape[0]
    res = m.grid_resolution
    reach = m.step_length * 1.5 + need + (0.0 if res is None else res * math.sqrt(2))
    if len(a) == 0:
        return np.full(n_a, math.inf)
    d_seg = _ref_distance(np.array([[x0, y0]]), a, b, per_segment=True)[0]
    d0 = float(d_seg.min())
    near = d_seg <= reach
    if not near.any():
        return np.full(n_a, d0 - reach)
    a, b = a[near], b[near]
    d = _ref_distance(paths[:, _STRIDE - 1::_STRIDE].reshape(-1, 2), a, b).reshape(n_a, -1)
    slack = 0.5 * _STRIDE * m.robot_params.max_speed * m.robot_params.control_dt
    value = d.min(axis=1) - min(need + slack, d0 - _CREEP_M)
    if res is not None:
        cells = np.floor(paths * (1.0 / res)).astype(np.int64)
        key = np.unique(((np.arange(n_a)[:, None] << 42) + ((cells[..., 0] + 2**20) << 21)
                         + (cells[..., 1] + 2**20)).ravel())
        heading = key >> 42
        ix = ((key >> 21) & (2**21 - 1)) - 2**20
        iy = (key & (2**21 - 1)) - 2**20
        dc = _ref_distance((np.stack([ix, iy], axis=1) + 0.5) * res, a, b)
        starts = np.flatnonzero(np.r_[True, heading[1:] != heading[:-1]])
        per_heading = np.full(n_a, np.inf)
        per_heading[heading[starts]] = np.minimum.reduceat(dc, starts)
        c0 = float(_ref_distance((np.floor(np.array([[x0, y0]]) / res) + 0.5) * res, a, b)[0])
        value = np.minimum(value, per_heading - min(need, c0 - _CREEP_M))
    return value


def _maskers(env_masker: ActionMasker):
    m = env_masker
    return {
        "env": m,
        "no_grid": ActionMasker(m.robot_params, m.step_length, m.lidar, m.headings,
                                m.robot_radius, margin=m.margin, grid_resolution=None),
        "fov270": ActionMasker(m.robot_params, m.step_length,
                               LidarParams(beams=64, fov=math.radians(270), range_max=6.0),
                               m.headings, m.robot_radius, margin=0.1,
                               grid_resolution=m.grid_resolution),
    }


@pytest.mark.parametrize("scenario", list_scenarios())
def test_clearances_equal_the_reference_bit_for_bit(scenario):
    env = gym.make("camp_mujoco/CampNav-v0", scenario=scenario, action_mask=True)
    u = env.unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(7)
    visited = []
    for _ in range(60):  # poses of a masked random walk: near racks and walls
        visited.append(np.array(u.backend.pose, float))
        allowed = np.flatnonzero(u.action_masks())
        _, _, terminated, truncated, _ = env.step(int(rng.choice(allowed)))
        if terminated or truncated:
            env.reset()
    layout = load_scenario(scenario).layout
    uniform = np.column_stack([rng.uniform(0, layout.width, 60),
                               rng.uniform(0, layout.depth, 60), rng.uniform(-4, 4, 60)])
    poses = np.concatenate([np.array(visited), uniform])
    near = 0
    for name, m in _maskers(u.sensing.masker).items():
        exact = cast_rays(layout, poses, m.lidar)
        noisy = add_noise(exact, LidarParams(beams=m.lidar.beams, fov=m.lidar.fov,
                                             range_max=m.lidar.range_max, noise_std=0.05),
                          np.random.default_rng(3))
        for ranges in (exact, noisy):
            for pose, r in zip(poses, ranges):
                got, want = m.clearances(pose, r), reference_clearances(m, pose, r)
                assert np.array_equal(got, want), (name, pose, got, want)
                near += bool(np.isfinite(want).all() and np.ptp(want) > 0)
    assert near > 50  # the path and grid checks ran, not only the far-from-everything exit
    env.close()
