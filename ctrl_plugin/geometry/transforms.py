"""Rigid transforms between frames (ego ⇄ world) for points and boxes.

Poses are ``(4, 4)`` homogeneous matrices, float64; ``ego2world`` maps ego-frame coordinates to
world coordinates (``p_world = R p_ego + t``). Boxes are LiDAR boxes ``(N, 7+)``
``(x, y, z_bottom, l, w, h, yaw)``; a box transform moves its **geometric centre** by the full
pose and adds the pose's rotation about z to ``yaw``. Boxes stay upright: roll and pitch of the
pose (a few tenths of a degree on real data) are not applied to the box orientation.
"""
import math
from typing import Optional

import numpy as np

from ._array import Array, check_boxes, copy, is_torch
from .boxes import wrap_yaw


def check_pose(pose: np.ndarray, name: str = 'pose', atol: float = 1e-3) -> np.ndarray:
    """Validate a rigid ``(4, 4)`` pose and return it as float64.

    Raises:
        ValueError: naming ``name`` when the shape is not ``(4, 4)``, a value is not finite,
            the last row is not ``(0, 0, 0, 1)`` or the rotation block is not orthonormal with
            determinant +1 (e.g. a singular, non-invertible matrix).
    """
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4):
        raise ValueError(f'{name}: expected a (4, 4) pose, got shape {pose.shape}')
    if not np.all(np.isfinite(pose)):
        raise ValueError(f'{name}: pose contains NaN or inf values')
    if not np.allclose(pose[3], (0.0, 0.0, 0.0, 1.0), atol=atol):
        raise ValueError(f'{name}: last row must be (0, 0, 0, 1), got {pose[3].tolist()}')
    rot = pose[:3, :3]
    det = float(np.linalg.det(rot))
    if abs(det - 1.0) > atol or not np.allclose(rot @ rot.T, np.eye(3), atol=atol):
        raise ValueError(f'{name}: rotation block is not a proper rotation (det={det:.6g}); '
                         'the pose is not an invertible rigid transform')
    return pose


def invert_pose(pose: np.ndarray) -> np.ndarray:
    """Inverse of a rigid ``(4, 4)`` pose (``R^T``, ``-R^T t``), float64."""
    pose = np.asarray(pose, dtype=np.float64)
    inv = np.eye(4)
    inv[:3, :3] = pose[:3, :3].T
    inv[:3, 3] = -pose[:3, :3].T @ pose[:3, 3]
    return inv


def pose_yaw(pose: np.ndarray) -> float:
    """Rotation of a pose about the z axis (radians): ``atan2(R[1, 0], R[0, 0])``."""
    pose = np.asarray(pose, dtype=np.float64)
    return math.atan2(pose[1, 0], pose[0, 0])


def relative_pose(source2world: np.ndarray, target2world: np.ndarray) -> np.ndarray:
    """Pose mapping ``source`` frame coordinates into the ``target`` frame:
    ``inv(target2world) @ source2world``."""
    return invert_pose(target2world) @ np.asarray(source2world, dtype=np.float64)


def yaw_pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """A ``(4, 4)`` pose from a translation (metres) and a rotation about z (radians)."""
    pose = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    pose[:2, :2] = ((c, -s), (s, c))
    pose[:3, 3] = (x, y, z)
    return pose


def transform_points(points: Array, pose: np.ndarray) -> Array:
    """Apply ``pose`` to the first three columns of ``points``.

    Args:
        points: ``(N, C)`` with ``C ≥ 3``; columns after ``x, y, z`` (intensity, time…) are kept.
        pose: ``(4, 4)`` rigid transform from the points' frame to the target frame.

    Returns:
        ``(N, C)`` points in the target frame, same dtype and array kind. The product is
        computed in float64 for numpy input.
    """
    if points.ndim != 2 or points.shape[1] < 3:
        raise ValueError(f'points: expected shape (N, C>=3), got {tuple(points.shape)}')
    out = copy(points)
    if is_torch(points):
        import torch
        pose_t = torch.as_tensor(pose, dtype=points.dtype, device=points.device)
        out[:, :3] = points[:, :3] @ pose_t[:3, :3].T + pose_t[:3, 3]
    else:
        pose = np.asarray(pose, dtype=np.float64)
        out[:, :3] = (points[:, :3].astype(np.float64) @ pose[:3, :3].T + pose[:3, 3])
    return out


def transform_boxes(boxes: Array, pose: np.ndarray) -> Array:
    """Move LiDAR boxes ``(N, 7+)`` into another frame (upright boxes, see module doc).

    The geometric centre ``(x, y, z_bottom + h/2)`` is transformed by the full pose, ``yaw``
    gains :func:`pose_yaw` and is wrapped to ``[-π, π)``; sizes and extra columns are kept.
    """
    check_boxes(boxes)
    if boxes.ndim != 2:
        raise ValueError(f'boxes: expected shape (N, 7), got {tuple(boxes.shape)}')
    out = copy(boxes)
    centres = copy(boxes[:, :3])
    centres[:, 2] = boxes[:, 2] + boxes[:, 5] / 2.0
    moved = transform_points(centres, pose)
    out[:, 0:2] = moved[:, 0:2]
    out[:, 2] = moved[:, 2] - boxes[:, 5] / 2.0
    out[:, 6] = wrap_yaw(boxes[:, 6] + pose_yaw(pose))
    return out


def ego_to_world_boxes(boxes: Array, ego2world: np.ndarray) -> Array:
    """Ego-frame boxes → world frame (see :func:`transform_boxes`)."""
    return transform_boxes(boxes, ego2world)


def world_to_ego_boxes(boxes: Array, ego2world: np.ndarray) -> Array:
    """World-frame boxes → the ego frame whose pose is ``ego2world``."""
    return transform_boxes(boxes, invert_pose(ego2world))


def world_to_ego_points(points: Array, ego2world: np.ndarray,
                        world2ego: Optional[np.ndarray] = None) -> Array:
    """World-frame points ``(N, C)`` → ego frame (``world2ego`` may be given precomputed)."""
    return transform_points(points, invert_pose(ego2world) if world2ego is None else world2ego)


def ego_to_world_points(points: Array, ego2world: np.ndarray) -> Array:
    """Ego-frame points ``(N, C)`` → world frame."""
    return transform_points(points, ego2world)
