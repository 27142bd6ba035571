"""Per-proposal jitter of a track's boxes (GT untouched)."""
import math

import numpy as np
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS


@TRANSFORMS.register_module()
class TrackProposalJitter(BaseTransform):
    """Perturb every proposal independently (paper's augmentation).

    Args:
        centre: maximal shift as fractions of ``(l, w, h)`` along the box axes (uniform;
            paper: 0.2, 0.2, 0.1).
        size_lw: range of the l and w factors (paper 0.8–1.2); size_h: of h (0.9–1.1).
        yaw: maximal |yaw change|, radians (paper: 0.2).
        prob: probability that a proposal is jittered (paper: 1, every proposal); the others
            keep the tracker's own error, which is what the refiner meets at test time.
    """

    def __init__(self, *, centre=(0.2, 0.2, 0.1), size_lw=(0.8, 1.2), size_h=(0.9, 1.1),
                 yaw: float = 0.2, prob: float = 1.0) -> None:
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f'TrackProposalJitter: prob must be in [0, 1], got {prob}')
        self.centre, self.size_lw, self.size_h, self.yaw = centre, size_lw, size_h, yaw
        self.prob = float(prob)

    def transform(self, results: dict) -> dict:
        """Jitter ``results['proposals']`` (a copy)."""
        b = np.array(results['proposals'], np.float64, copy=True)
        orig = b.copy()
        n = len(b)
        if n:
            local = np.random.uniform(-1, 1, (n, 3)) * np.asarray(self.centre) * b[:, 3:6]
            c, s = np.cos(b[:, 6]), np.sin(b[:, 6])
            b[:, 0] += c * local[:, 0] - s * local[:, 1]
            b[:, 1] += s * local[:, 0] + c * local[:, 1]
            centre_z = b[:, 2] + b[:, 5] / 2 + local[:, 2]
            b[:, 3] *= np.random.uniform(*self.size_lw, n)
            b[:, 4] *= np.random.uniform(*self.size_lw, n)
            b[:, 5] *= np.random.uniform(*self.size_h, n)
            b[:, 2] = centre_z - b[:, 5] / 2
            b[:, 6] = (b[:, 6] + np.random.uniform(-self.yaw, self.yaw, n) + math.pi) % (
                2 * math.pi) - math.pi
            if self.prob < 1.0:
                keep = np.random.uniform(0, 1, n) >= self.prob
                b[keep] = orig[keep]
        results['proposals'] = b
        return results
