"""HeadingFromMotion: the registered adapter of
:func:`~.motion_heading.orient_trackset_by_motion`."""
import math
from typing import Sequence as Seq

import numpy as np
from mmdet3d.registry import TASK_UTILS

from ..structures import DEFAULT_CLASSES, Sequence, TrackSet
from .motion_heading import check_motion_settings, orient_trackset_by_motion


@TASK_UTILS.register_module()
class HeadingFromMotion:
    """Point each box of the tracks of ``classes`` the way its track travels (ours, not in
    the paper; algorithm in :mod:`.motion_heading`): the box axis is kept, only its way
    (yaw or yaw + π) is set, unless ``turn_axis``. Meant for a base detector that sees one
    frame and so cannot tell front from back. Works without the registry too:
    ``HeadingFromMotion(classes=('Pedestrian',))(trackset, sequence)``.

    Args:
        classes: class names whose tracks are pointed.
        class_names: names of the TrackSet's label indices.
        window: seconds of the centred window the travel is measured over.
        min_speed: m/s of travel from which a box counts as moving (slower boxes take the
            way of the nearest moving box of their track).
        max_angle: rad between the box axis and the travel direction up to which the
            travel sets the way (π/4: a box moving across its axis is not used).
        majority: a track none of whose boxes is set by its travel (parked, standing) takes
            the way most of its boxes point (score-weighted); False leaves it as it is.
        turn_axis: a moving box whose axis lies across the travel (within ``max_angle`` of
            its normal) is turned by ±π/2 with length and width swapped (same footprint,
            IoU unchanged), and the standing boxes of its track follow in the same way; for
            near-square boxes whose axis the detector cannot tell (pedestrians). False: the
            axis is kept and such boxes are not used.
    """

    def __init__(self, *, classes: Seq[str] = ('Pedestrian', 'Cyclist'),
                 class_names: Seq[str] = DEFAULT_CLASSES, window: float = 1.0,
                 min_speed: float = 0.5, max_angle: float = math.pi / 4,
                 majority: bool = True, turn_axis: bool = False) -> None:
        unknown = set(classes) - set(class_names)
        if unknown:
            raise ValueError(f'HeadingFromMotion: classes {sorted(unknown)} not in '
                             f'class_names {list(class_names)}')
        self.labels = {list(class_names).index(c) for c in classes}
        self.kwargs = dict(window=float(window), min_speed=float(min_speed),
                           max_angle=float(max_angle), majority=bool(majority),
                           turn_axis=bool(turn_axis))
        check_motion_settings(self.kwargs['window'], self.kwargs['min_speed'],
                              self.kwargs['max_angle'])

    def __call__(self, trackset: TrackSet, sequence: Sequence, **kwargs) -> TrackSet:
        """The TrackSet with its boxes pointed; ``sequence`` gives the frame times."""
        if len(sequence.frames) < (trackset.num_frames or 0):
            raise ValueError(f'HeadingFromMotion: sequence {sequence.name!r} has '
                             f'{len(sequence.frames)} frames, trackset '
                             f'{trackset.sequence_name!r} {trackset.num_frames}')
        times = np.array([f.timestamp for f in sequence.frames], dtype=np.float64)
        return orient_trackset_by_motion(trackset, times, self.labels, **self.kwargs)
