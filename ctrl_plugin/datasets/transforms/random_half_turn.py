"""``RandomHalfTurn``: rotate a frame sample by π about the LiDAR z axis (training
augmentation, ours; the released FSD mirrors instead)."""
import math

import numpy as np
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS


@TRANSFORMS.register_module()
class RandomHalfTurn(BaseTransform):
    """With probability ``prob``, turn the sample by π about the sensor's z axis: points
    ``(x, y, z) → (−x, −y, z)`` (ego frame, metres; other columns kept) and every box of
    ``gt_bboxes_3d`` (mmdet3d LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)``) moved alike with
    ``yaw → yaw + π`` (wrapped by the box structure).

    This is ``RandomFlip3D`` with both BEV flips drawn together: a rotation, so it keeps the
    handedness of the traffic (which side of a road a car drives on, seen from the ego) that
    each single mirror flip inverts, while still showing each object on the opposite side.

    Args:
        prob: probability of the half turn per sample, in [0, 1]. ``prob=0`` draws no random
            number, so a pipeline with it is bitwise the pipeline without it.

    Writes ``results['pcd_half_turn']`` (bool).
    """

    def __init__(self, *, prob: float = 0.5) -> None:
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f'RandomHalfTurn: prob must be in [0, 1], got {prob!r}')
        self.prob = prob

    def transform(self, results: dict) -> dict:
        """Draw and apply the half turn."""
        turned = self.prob > 0 and bool(np.random.rand() < self.prob)
        if turned:
            results['points'].rotate(math.pi)
            if 'gt_bboxes_3d' in results:
                results['gt_bboxes_3d'].rotate(math.pi)
        results['pcd_half_turn'] = turned
        return results

    def __repr__(self) -> str:
        return f'{type(self).__name__}(prob={self.prob})'
