"""Global augmentation of a whole track: rotation about z, scaling, z translation."""
import math

import numpy as np
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS

BOX_KEYS = ('proposals', 'gt_boxes')


def rot_scale_trans(results: dict, angle: float, scale: float, dz: float) -> dict:
    """Apply ``p ← s · Rz(angle) · p + (0, 0, dz)`` to points and boxes (yaw += angle, sizes
    × s) in place; returns ``results``."""
    c, s_ = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s_], [s_, c]])
    pts = results['points']
    if len(pts):
        pts[:, :2] = (pts[:, :2] @ rot.T) * scale
        pts[:, 2] = pts[:, 2] * scale + dz
    for key in BOX_KEYS:
        if key in results and len(results[key]):
            b = np.asarray(results[key], np.float64)
            centre_z = b[:, 2] + b[:, 5] / 2
            b[:, :2] = (b[:, :2] @ rot.T) * scale
            b[:, 3:6] *= scale
            b[:, 2] = centre_z * scale + dz - b[:, 5] / 2
            b[:, 6] = (b[:, 6] + angle + math.pi) % (2 * math.pi) - math.pi
            results[key] = b
    return results


@TRANSFORMS.register_module()
class TrackGlobalRotScaleTrans(BaseTransform):
    """Rotate, scale and shift (in z) a whole track sample — points, proposals and GT alike.

    Args:
        rot_range: rotation about z, radians, uniform (paper: ±0.78).
        scale_range: uniform scale factor (paper: 0.95–1.05).
        z_shift: maximal |z translation|, metres, uniform (paper: 0.2).

    Writes ``results['global_aug'] = (angle, scale, dz)`` so the inverse can be applied.
    """

    def __init__(self, *, rot_range=(-0.78, 0.78), scale_range=(0.95, 1.05),
                 z_shift: float = 0.2) -> None:
        self.rot_range, self.scale_range, self.z_shift = rot_range, scale_range, z_shift

    def transform(self, results: dict) -> dict:
        """Draw and apply one rotation/scale/shift."""
        angle = float(np.random.uniform(*self.rot_range))
        scale = float(np.random.uniform(*self.scale_range))
        dz = float(np.random.uniform(-self.z_shift, self.z_shift))
        results['points'] = np.array(results['points'], copy=True)
        rot_scale_trans(results, angle, scale, dz)
        results['global_aug'] = (angle, scale, dz)
        return results


def invert_rot_scale_trans(results: dict, angle: float, scale: float, dz: float) -> dict:
    """Undo :func:`rot_scale_trans` (for tests and for mapping predictions back)."""
    pts = results['points']
    if len(pts):
        pts[:, 2] -= dz
    for key in BOX_KEYS:
        if key in results and len(results[key]):
            b = results[key]
            centre_z = b[:, 2] + b[:, 5] / 2 - dz
            b[:, 2] = centre_z - b[:, 5] / 2
    return rot_scale_trans(results, -angle, 1.0 / scale, 0.0)
