"""Random flips of a whole track sample."""
import math

import numpy as np
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS

BOX_KEYS = ('proposals', 'gt_boxes')


def flip(results: dict, axis: str) -> dict:
    """Mirror points and boxes in place: ``axis='x'`` flips along x (``y → −y``, ``yaw →
    −yaw``), ``axis='y'`` along y (``x → −x``, ``yaw → π − yaw``)."""
    col = 1 if axis == 'x' else 0
    if len(results['points']):
        results['points'][:, col] *= -1
    for key in BOX_KEYS:
        if key in results and len(results[key]):
            b = np.asarray(results[key], np.float64)
            b[:, col] *= -1
            b[:, 6] = -b[:, 6] if axis == 'x' else math.pi - b[:, 6]
            b[:, 6] = (b[:, 6] + math.pi) % (2 * math.pi) - math.pi
            results[key] = b
    return results


@TRANSFORMS.register_module()
class TrackRandomFlip(BaseTransform):
    """Flip along x and along y, each with its probability (paper: 0.5 each).

    Args:
        flip_x: probability of ``y → −y``; flip_y: probability of ``x → −x``.

    Writes ``results['flips']`` (the axes flipped, in order).
    """

    def __init__(self, *, flip_x: float = 0.5, flip_y: float = 0.5) -> None:
        self.flip_x, self.flip_y = flip_x, flip_y

    def transform(self, results: dict) -> dict:
        """Draw and apply the flips."""
        results['points'] = np.array(results['points'], copy=True)
        done = []
        for axis, prob in (('x', self.flip_x), ('y', self.flip_y)):
            if np.random.rand() < prob:
                flip(results, axis)
                done.append(axis)
        results['flips'] = done
        return results
