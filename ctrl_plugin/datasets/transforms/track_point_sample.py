"""Random subset of a track's points (bounds memory and time on small machines)."""
import numpy as np
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS


@TRANSFORMS.register_module()
class TrackPointSample(BaseTransform):
    """Keep at most ``max_points`` points of the whole track (uniformly at random; all when
    fewer). ``point_frame`` follows the points.

    Args:
        max_points: points kept per track.
    """

    def __init__(self, *, max_points: int = 16384) -> None:
        self.max_points = max_points

    def transform(self, results: dict) -> dict:
        """Subsample ``points`` and ``point_frame`` (order by frame is kept)."""
        n = len(results['points'])
        if n > self.max_points:
            keep = np.sort(np.random.choice(n, self.max_points, replace=False))
            results['points'] = results['points'][keep]
            results['point_frame'] = results['point_frame'][keep]
        return results
