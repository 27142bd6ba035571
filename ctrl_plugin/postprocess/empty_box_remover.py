"""EmptyBoxRemover: the registered adapter of :func:`~.box_points.remove_empty_boxes`."""
from typing import Callable, Optional

from mmdet3d.registry import TASK_UTILS

from ..structures import Sequence, TrackSet
from .box_points import EmptyRemoval, crop_track_points, remove_empty_boxes


@TASK_UTILS.register_module()
class EmptyBoxRemover:
    """Remove every track box holding fewer than ``min_points`` LiDAR points of its own frame
    (paper §3.4: annotators do not label empty boxes). Works without the registry too:
    ``EmptyBoxRemover(min_points=1)(trackset, sequence)``.

    Args:
        min_points: points a box must hold to be kept (default 1: drop empty boxes).
    """

    def __init__(self, *, min_points: int = 1) -> None:
        if int(min_points) != min_points or min_points < 0:
            raise ValueError(f'EmptyBoxRemover: min_points must be an int >= 0, got '
                             f'{min_points}')
        self.min_points = int(min_points)

    def run(self, trackset: TrackSet, sequence: Sequence,
            on_frame: Optional[Callable[[int], None]] = None) -> EmptyRemoval:
        """The kept boxes and the per-class counts of removed/kept boxes."""
        crops = crop_track_points(trackset, sequence, keep_points=False, on_frame=on_frame)
        return remove_empty_boxes(trackset, {k: v.counts for k, v in crops.items()},
                                  self.min_points)

    def __call__(self, trackset: TrackSet, sequence: Sequence, **kwargs) -> TrackSet:
        """The TrackSet without its empty boxes."""
        return self.run(trackset, sequence, kwargs.get('on_frame')).trackset
