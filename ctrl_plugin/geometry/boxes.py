"""Box conventions and conversions (pure functions, numpy or torch).

Layouts (every box is one row; extra columns after the 7th, e.g. velocities, are kept as they are):

* **LiDAR (ours, mmdet3d 1.x)**: ``(x, y, z_bottom, l, w, h, yaw)``; ``z_bottom`` is the z of the
  bottom face centre, ``l`` is along the heading, ``yaw`` counter-clockwise from +x, radians.
* **Waymo / centre**: ``(x, y, z_centre, l, w, h, heading)`` — same as LiDAR but with the
  geometric centre's z. Used by the Waymo readers and the evaluation export.
* **PandaSet**: centre ``position.{x,y,z}``, ``dimensions.x`` = width, ``dimensions.y`` = length,
  ``dimensions.z`` = height, and object heading = ``yaw + π/2`` (the box's local +y is forward).

Units: metres and radians. Shapes: ``(..., 7)`` unless stated otherwise.
"""
import math
from typing import Sequence as Seq
from typing import Union

import numpy as np

from ._array import Array, check_boxes, copy, is_torch, stack

TWO_PI = 2.0 * math.pi


def wrap_yaw(yaw: Array, period: float = TWO_PI) -> Array:
    """Wrap angles into ``[-period/2, period/2)``.

    Args:
        yaw: angles in radians, any shape.
        period: the period; ``2π`` for headings, ``π`` for orientation without direction.

    Returns:
        Wrapped angles, same shape and array kind.
    """
    half = period / 2.0
    return (yaw + half) % period - half


def bottom_to_center(boxes: Array) -> Array:
    """LiDAR bottom-z boxes ``(..., 7)`` → centre-z (Waymo) boxes: ``z += h / 2``."""
    check_boxes(boxes)
    out = copy(boxes)
    out[..., 2] = boxes[..., 2] + boxes[..., 5] / 2.0
    return out


def center_to_bottom(boxes: Array) -> Array:
    """Centre-z (Waymo) boxes ``(..., 7)`` → LiDAR bottom-z boxes: ``z -= h / 2``."""
    check_boxes(boxes)
    out = copy(boxes)
    out[..., 2] = boxes[..., 2] - boxes[..., 5] / 2.0
    return out


# The Waymo layout is the centre-z layout; the names say what a reader expects at the edges.
waymo_to_lidar = center_to_bottom
lidar_to_waymo = bottom_to_center


def pandaset_to_lidar(position: np.ndarray, dimensions: np.ndarray,
                      yaw: np.ndarray) -> np.ndarray:
    """PandaSet cuboids → LiDAR boxes in the same (PandaSet world) frame.

    Args:
        position: ``(N, 3)`` box centres (``position.x/y/z``), metres.
        dimensions: ``(N, 3)`` as ``(dimensions.x = width, dimensions.y = length,
            dimensions.z = height)``, metres.
        yaw: ``(N,)`` PandaSet yaw, radians (object heading is ``yaw + π/2``).

    Returns:
        ``(N, 7)`` float64 boxes ``(x, y, z_bottom, l, w, h, heading)`` with heading wrapped to
        ``[-π, π)``.
    """
    position = np.asarray(position, dtype=np.float64).reshape(-1, 3)
    dimensions = np.asarray(dimensions, dtype=np.float64).reshape(-1, 3)
    yaw = np.asarray(yaw, dtype=np.float64).reshape(-1)
    length, width, height = dimensions[:, 1], dimensions[:, 0], dimensions[:, 2]
    heading = wrap_yaw(yaw + math.pi / 2.0)
    return np.stack([position[:, 0], position[:, 1], position[:, 2] - height / 2.0,
                     length, width, height, heading], axis=1)


def lidar_to_pandaset(boxes: np.ndarray) -> np.ndarray:
    """LiDAR boxes ``(N, 7)`` → PandaSet columns ``(px, py, pz, dx=w, dy=l, dz=h, yaw)``.

    The inverse of :func:`pandaset_to_lidar` (yaw wrapped to ``[-π, π)``).
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    x, y, z, length, width, height, heading = boxes.T
    return np.stack([x, y, z + height / 2.0, width, length, height,
                     wrap_yaw(heading - math.pi / 2.0)], axis=1)


def expand_boxes(boxes: Array, extra: Union[float, Seq[float]]) -> Array:
    """Grow boxes by ``extra`` metres **in total** along l, w, h, keeping the geometric centre.

    ``extra=2.0`` adds 1 m on each side of every dimension (the paper's track crop); the bottom
    moves down by ``extra_h / 2`` so the centre stays put.

    Args:
        boxes: ``(..., 7)`` LiDAR boxes.
        extra: one number for all three dimensions, or ``(extra_l, extra_w, extra_h)``, metres.

    Returns:
        Expanded boxes, same shape and array kind.
    """
    check_boxes(boxes)
    if np.isscalar(extra):
        extra = (float(extra),) * 3
    extra_l, extra_w, extra_h = (float(e) for e in extra)
    out = copy(boxes)
    out[..., 3] = boxes[..., 3] + extra_l
    out[..., 4] = boxes[..., 4] + extra_w
    out[..., 5] = boxes[..., 5] + extra_h
    out[..., 2] = boxes[..., 2] - extra_h / 2.0
    return out


def bev_corners(boxes: Array) -> Array:
    """BEV corners of LiDAR boxes, counter-clockwise from front-left.

    Args:
        boxes: ``(N, 7)``.

    Returns:
        ``(N, 4, 2)`` corner ``(x, y)`` in the boxes' frame, metres.
    """
    check_boxes(boxes)
    lib = _lib(boxes)
    cos, sin = lib.cos(boxes[:, 6]), lib.sin(boxes[:, 6])
    half_l, half_w = boxes[:, 3] / 2.0, boxes[:, 4] / 2.0
    local = [(half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w)]
    corners = []
    for dx, dy in local:
        corners.append(stack([boxes[:, 0] + dx * cos - dy * sin,
                              boxes[:, 1] + dx * sin + dy * cos], boxes))
    return stack(corners, boxes, axis=1)


def box_corners_3d(boxes: Array) -> Array:
    """``(N, 8, 3)`` corners of LiDAR boxes ``(N, 7)``: the four :func:`bev_corners` at the
    bottom (``z_bottom``), then the same four at the top (``z_bottom + h``), metres."""
    bev = bev_corners(boxes)
    lib = _lib(boxes)
    z0 = boxes[:, 2][:, None] + 0 * bev[..., 0]
    z1 = z0 + boxes[:, 5][:, None]
    bottom = stack([bev[..., 0], bev[..., 1], z0], boxes, axis=2)
    top = stack([bev[..., 0], bev[..., 1], z1], boxes, axis=2)
    return np.concatenate([bottom, top], 1) if lib is np else lib.cat([bottom, top], 1)


def box_volume(boxes: Array) -> Array:
    """Volume ``l · w · h`` of ``(..., 7)`` boxes, cubic metres."""
    check_boxes(boxes)
    return boxes[..., 3] * boxes[..., 4] * boxes[..., 5]


def _lib(x: Array):
    import torch
    return torch if is_torch(x) else np
