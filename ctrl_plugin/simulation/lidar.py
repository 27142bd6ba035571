"""A spinning LiDAR ray-cast against the world with open3d's ``RaycastingScene``.

Default: 64 beams from +2.4° to −17.6° elevation (denser near the horizon, like Waymo's top
LiDAR), 2000 azimuth steps, 75 m range, mounted 2.0 m above the ego origin. Returns carry
Gaussian range noise, random drop-outs and an intensity from the hit object's reflectivity and
the incidence angle. Points are returned in the **ego** frame with the id of the object hit,
so GT ``num_lidar_pts`` are counts of actual returns.
"""
import math
from dataclasses import dataclass
from typing import List, NamedTuple

import numpy as np


@dataclass
class LidarConfig:
    """Sensor model (angles in degrees, distances in metres).

    Attributes:
        num_beams: vertical channels.
        elevation_max, elevation_min: beam elevation range, degrees.
        azimuth_steps: firings per revolution.
        max_range: returns beyond it are dropped, m.
        mount_height: sensor origin above the ego origin, m.
        range_noise: std of the Gaussian range error, m.
        drop_prob: probability that a return is lost.
    """

    num_beams: int = 64
    elevation_max: float = 2.4
    elevation_min: float = -17.6
    azimuth_steps: int = 2000
    max_range: float = 75.0
    mount_height: float = 2.0
    range_noise: float = 0.02
    drop_prob: float = 0.05

    def directions(self) -> np.ndarray:
        """``(num_beams * azimuth_steps, 3)`` unit ray directions in the ego frame."""
        u = np.linspace(0.0, 1.0, self.num_beams)
        elev = np.deg2rad(self.elevation_max - (self.elevation_max - self.elevation_min)
                          * u ** 1.4)  # denser near the horizon
        az = np.linspace(-math.pi, math.pi, self.azimuth_steps, endpoint=False)
        e, a = np.meshgrid(elev, az, indexing='ij')
        return np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)],
                        -1).reshape(-1, 3)


class Scan(NamedTuple):
    """One revolution: ``points (N, 5)`` float32 ego-frame ``x, y, z, intensity, ring``
    (ring = beam index / (num_beams − 1)), and ``object_ids (N,)`` int64 — index into the
    ``objects`` passed to :func:`scan` (−1 for the ground)."""

    points: np.ndarray
    object_ids: np.ndarray


def scan(cfg: LidarConfig, ego2world: np.ndarray, ground: tuple, objects: List[tuple],
         rng: np.random.Generator, directions: np.ndarray = None) -> Scan:
    """Cast one revolution.

    Args:
        cfg: sensor model.
        ego2world: ``(4, 4)`` pose of the ego frame.
        ground: ``(vertices (V, 3), triangles (T, 3))`` world-frame ground mesh.
        objects: list of ``(vertices (V, 3) world, triangles (T, 3), reflectivity)``.
        rng: randomness of noise and drop-outs.
        directions: precomputed :meth:`LidarConfig.directions` (optional).
    """
    import open3d as o3d

    dirs_ego = cfg.directions() if directions is None else directions
    verts, tris, tri_owner = [ground[0]], [ground[1]], [np.full(len(ground[1]), -1)]
    offset = len(ground[0])
    reflect = np.array([o[2] for o in objects] + [0.2])  # last entry: ground
    for k, (v, t, _) in enumerate(objects):
        verts.append(v)
        tris.append(t + offset)
        tri_owner.append(np.full(len(t), k))
        offset += len(v)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.concatenate(verts).astype(np.float32)),
                        o3d.core.Tensor(np.concatenate(tris).astype(np.uint32)))
    owner = np.concatenate(tri_owner)
    rot = ego2world[:3, :3]
    origin_ego = np.array([0.0, 0.0, cfg.mount_height])
    origin = rot @ origin_ego + ego2world[:3, 3]
    dirs = dirs_ego @ rot.T
    rays = np.concatenate([np.broadcast_to(origin, dirs.shape), dirs], 1).astype(np.float32)
    hit = scene.cast_rays(o3d.core.Tensor(rays))
    t_hit = hit['t_hit'].numpy()
    ok = np.isfinite(t_hit) & (t_hit < cfg.max_range)
    ok &= rng.random(len(t_hit)) >= cfg.drop_prob
    idx = np.flatnonzero(ok)
    prim = hit['primitive_ids'].numpy()[idx].astype(np.int64)
    obj = owner[prim]
    normals = hit['primitive_normals'].numpy()[idx]
    cos_inc = np.abs(np.sum(normals * dirs[idx], axis=1))
    rng_noisy = t_hit[idx] + rng.normal(0.0, cfg.range_noise, idx.size)
    xyz = origin_ego + dirs_ego[idx] * rng_noisy[:, None]
    intensity = np.clip(reflect[obj] * (0.3 + 0.7 * cos_inc) * rng.uniform(0.85, 1.15, idx.size),
                        0.0, 1.0)
    ring = (idx // cfg.azimuth_steps) / max(1, cfg.num_beams - 1)
    points = np.c_[xyz, intensity, ring].astype(np.float32)
    return Scan(points, obj)
