"""One deterministic test-time view of a whole track sample (Track TTA)."""
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS

from ...geometry.tta_views import TTAView, apply_view_boxes, apply_view_points

BOX_KEYS = ('proposals', 'gt_boxes')


@TRANSFORMS.register_module()
class TrackTTAView(BaseTransform):
    """Show a track in one fixed view: flip along x, then along y, then rotate about z
    (:class:`~ctrl_plugin.geometry.tta_views.TTAView`), points and boxes alike, in the
    track's reference pose. Appends the view to ``results['tta_view']`` (a tuple of view
    tuples, in the order applied) so the refiner maps its boxes back through the whole chain
    (:class:`~ctrl_plugin.models.detectors.TrackRefiner`).

    Use it inside ``TestTimeAug`` in a ``tta_pipeline``, one instance per view; two lists of
    views in ``TestTimeAug`` give their product (double flip × rotations, see
    ``configs/_base_/track_refiner.py``).

    Args:
        flip_x: mirror along x (``y → −y``).
        flip_y: mirror along y (``x → −x``).
        rotation: radians about z, counter-clockwise.
    """

    def __init__(self, *, flip_x: bool = False, flip_y: bool = False,
                 rotation: float = 0.0) -> None:
        self.view = TTAView(bool(flip_x), bool(flip_y), float(rotation))

    def transform(self, results: dict) -> dict:
        """Apply the view (new arrays; the input sample is not modified)."""
        results = dict(results)
        results['points'] = apply_view_points(results['points'], self.view)
        for key in BOX_KEYS:
            if key in results:
                results[key] = apply_view_boxes(results[key], self.view)
        results['tta_view'] = tuple(results.get('tta_view') or ()) + (tuple(self.view),)
        return results

    def __repr__(self) -> str:
        return f'{type(self).__name__}{tuple(self.view)}'
