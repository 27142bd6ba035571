"""Low-poly triangle meshes of the synthetic world (pure numpy).

Every builder returns a :class:`Mesh` in its **object frame**: origin at the bottom centre of
the object's GT box, +x forward (along the length), +y left, +z up, metres. Shapes are richer
than their box (a car has body, cabin and wheels; a pedestrian torso, legs and head; a cyclist
a bike and a rider), so box fitting and registration have real geometry to use, and every
vertex stays inside the GT box of size ``(l, w, h)``.
"""
import math
from typing import List, NamedTuple

import numpy as np


class Mesh(NamedTuple):
    """Triangle mesh: ``vertices (V, 3)`` float64, ``triangles (T, 3)`` int32."""

    vertices: np.ndarray
    triangles: np.ndarray


_BOX_TRIS = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                      [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]],
                     dtype=np.int32)


def merge(meshes: List[Mesh]) -> Mesh:
    """Concatenate meshes into one."""
    verts, tris, offset = [], [], 0
    for m in meshes:
        verts.append(m.vertices)
        tris.append(m.triangles + offset)
        offset += len(m.vertices)
    return Mesh(np.concatenate(verts), np.concatenate(tris).astype(np.int32))


def cuboid(length: float, width: float, height: float, x: float = 0.0, y: float = 0.0,
           z: float = 0.0) -> Mesh:
    """Axis-aligned cuboid with bottom centre at ``(x, y, z)``."""
    hx, hy = length / 2, width / 2
    v = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0],
                  [-hx, -hy, height], [hx, -hy, height], [hx, hy, height], [-hx, hy, height]],
                 dtype=np.float64) + (x, y, z)
    return Mesh(v, _BOX_TRIS.copy())


def cylinder(radius: float, height: float, x: float = 0.0, y: float = 0.0, z: float = 0.0,
             segments: int = 8, axis: str = 'z') -> Mesh:
    """Closed cylinder (prism with ``segments`` sides); ``axis`` 'z' (upright) or 'y'."""
    ang = np.linspace(0, 2 * math.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(ang), radius * np.sin(ang)], 1)
    if axis == 'z':
        bottom = np.c_[ring, np.zeros(segments)]
        top = np.c_[ring, np.full(segments, height)]
    else:  # along y, centred: a wheel
        bottom = np.c_[ring[:, 0], np.full(segments, -height / 2), ring[:, 1]]
        top = np.c_[ring[:, 0], np.full(segments, height / 2), ring[:, 1]]
    centre_b = bottom.mean(0, keepdims=True)
    centre_t = top.mean(0, keepdims=True)
    v = np.concatenate([bottom, top, centre_b, centre_t]) + (x, y, z)
    tris = []
    for i in range(segments):
        j = (i + 1) % segments
        tris += [[i, j, segments + j], [i, segments + j, segments + i],
                 [2 * segments, j, i], [2 * segments + 1, segments + i, segments + j]]
    return Mesh(v, np.array(tris, dtype=np.int32))


def sphere(radius: float, x: float = 0.0, y: float = 0.0, z: float = 0.0,
           noise: float = 0.0, rng: np.random.Generator = None) -> Mesh:
    """Icosphere (one subdivision, 80 faces) centred at ``(x, y, z)``; ``noise`` perturbs the
    radius per vertex (fraction), for vegetation blobs."""
    t = (1 + math.sqrt(5)) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 dtype=np.float64)
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    verts = list(v / np.linalg.norm(v, axis=1, keepdims=True))
    cache, faces = {}, []

    def mid(a, b):
        key = (min(a, b), max(a, b))
        if key not in cache:
            m = (verts[a] + verts[b]) / 2
            verts.append(m / np.linalg.norm(m))
            cache[key] = len(verts) - 1
        return cache[key]

    for a, b, c in f:
        ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
        faces += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
    verts = np.array(verts)
    scale = radius * (1 + (noise * rng.uniform(-1, 1, len(verts)) if noise else 0))
    return Mesh(verts * np.asarray(scale).reshape(-1, 1) + (x, y, z),
                np.array(faces, dtype=np.int32))


def car(length: float, width: float, height: float) -> Mesh:
    """Body (wheel clearance to 0.6 h), a cabin set back (0.6 h to h) and four wheels."""
    wheel_r = min(0.18 * height, 0.35)
    body = cuboid(length, width, 0.6 * height - wheel_r * 0.8, z=wheel_r * 0.8)
    cabin = cuboid(0.55 * length, 0.9 * width, 0.4 * height, x=-0.08 * length, z=0.6 * height)
    wheels = [cylinder(wheel_r, 0.2, x=sx * 0.33 * length, y=sy * (width / 2 - 0.1), z=wheel_r,
                       axis='y') for sx in (-1, 1) for sy in (-1, 1)]
    return merge([body, cabin] + wheels)


def pedestrian(length: float, width: float, height: float) -> Mesh:
    """Two legs, a torso and a head inside an ``l × w × h`` box."""
    r = 0.5 * min(length, width)
    legs = [cylinder(0.35 * r, 0.48 * height, y=s * 0.45 * r, segments=6) for s in (-1, 1)]
    torso = cylinder(0.8 * r, 0.35 * height, z=0.48 * height)
    head = sphere(min(0.5 * r, 0.085 * height), z=0.91 * height)
    return merge(legs + [torso, head])


def cyclist(length: float, width: float, height: float) -> Mesh:
    """Two wheels, a frame and a rider (torso and head) inside an ``l × w × h`` box."""
    wheel_r = min(0.2 * length, 0.33)
    wheels = [cylinder(wheel_r, 0.08, x=s * (length / 2 - wheel_r), z=wheel_r, axis='y',
                       segments=10) for s in (-1, 1)]
    frame = cuboid(length - 2 * wheel_r, 0.12, 0.15, z=1.3 * wheel_r)
    torso = cylinder(0.28 * width, 0.35 * height, x=-0.05 * length, z=0.45 * height)
    head = sphere(0.09 * height, x=0.02 * length, z=0.9 * height)
    return merge(wheels + [frame, torso, head])


def pole(radius: float, height: float) -> Mesh:
    """A street pole."""
    return cylinder(radius, height, segments=6)


def wall(length: float, thickness: float, height: float) -> Mesh:
    """A wall segment along x."""
    return cuboid(length, thickness, height)


def blob(radius: float, rng: np.random.Generator) -> Mesh:
    """A vegetation blob: a noisy sphere resting on the ground."""
    return sphere(radius, z=radius * 0.9, noise=0.25, rng=rng)


def place(mesh: Mesh, x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """Vertices of ``mesh`` moved to world pose ``(x, y, z, yaw)``: ``(V, 3)``."""
    c, s = math.cos(yaw), math.sin(yaw)
    v = mesh.vertices
    return np.c_[x + c * v[:, 0] - s * v[:, 1], y + s * v[:, 0] + c * v[:, 1], z + v[:, 2]]
