"""TrackCoherenceOptimizer: TCO (:mod:`.tco`) over every quasi-rigid track of a TrackSet."""
from typing import Callable, Dict, NamedTuple, Optional
from typing import Sequence as Seq

import numpy as np
from mmdet3d.registry import TASK_UTILS

from ..structures import DEFAULT_CLASSES, Sequence, Track, TrackSet
from .box_points import crop_track_points
from .gt_base_boxes import BaseBox
from .tco import TCOResult, TCOSettings, optimize_track_coherence

CLASSES = DEFAULT_CLASSES


class TCOOutput(NamedTuple):
    """TrackSet after TCO and the per-track details."""

    trackset: TrackSet
    results: Dict[str, TCOResult]   #: track_id → result (quasi-rigid tracks only)


@TASK_UTILS.register_module()
class TrackCoherenceOptimizer:
    """Track coherence optimisation of every track of a quasi-rigid class (see :mod:`.tco`
    for the algorithm; the other tracks pass unchanged). Works without the registry too.

    Args:
        classes: class names optimised (paper: vehicles and cyclists).
        class_names: names of the TrackSet's label indices.
        preset: the starting settings, a name of :data:`~.tco.TCO_PRESETS`: ``'ours'`` (the
            default: the paper's procedure with a trust region, the median anchor and shape
            caps), ``'paper'`` (exactly the paper's) or ``'sparse'`` (ours with generalized
            ICP for sparse LiDAR shapes).
        crop_margin: metres added to length, width and height of the (largest) box when the
            points are first cropped, so a given base box that sits beside the track's box
            still gets all its points (the exact crop is done in box coordinates).
        **settings: fields of :class:`~.tco.TCOSettings` that override the preset (units
            there: ``k`` neighbours, ``min_points``, ``height_margin`` m, ``margin_below`` m,
            ``xy_margin`` m, ``max_correspondence`` m, ``icp_iterations``, ``icp_tolerance``,
            ``max_shape_points``, ``voxel_size`` m, ``edge_prune_threshold``,
            ``align_sizes``, ``max_translation`` m, ``max_rotation`` rad, ``anchor``,
            ``icp``, ``reference_gate``); an unknown name is an error naming it.
    """

    def __init__(self, *, classes: Seq[str] = ('Car', 'Cyclist'),
                 class_names: Seq[str] = CLASSES, preset: str = 'ours',
                 crop_margin: float = 1.0, **settings) -> None:
        unknown = set(classes) - set(class_names)
        if unknown:
            raise ValueError(f'TrackCoherenceOptimizer: classes {sorted(unknown)} not in '
                             f'class_names {list(class_names)}')
        self.labels = {list(class_names).index(c) for c in classes}
        self.preset = preset
        self.settings = TCOSettings.preset(preset, **settings)
        if not np.isfinite(crop_margin) or crop_margin < 0:
            raise ValueError(f'TrackCoherenceOptimizer: crop_margin must be >= 0, got '
                             f'{crop_margin}')
        self.crop_margin = float(crop_margin)

    def _crop_boxes(self, track: Track, base: Optional[BaseBox]) -> np.ndarray:
        """Per-frame boxes with the track's largest size (and the base box's) plus margins."""
        sizes = track.boxes_world[:, 3:6]
        if base is not None:
            sizes = np.vstack([sizes, base.box[3:6]])
        size = sizes.max(0) + self.crop_margin
        size[:2] += self.settings.xy_margin
        size[2] += 2 * self.settings.height_margin  # centred: covers either side
        out = track.boxes_world.copy()
        centre_z = out[:, 2] + out[:, 5] / 2
        out[:, 3:6] = size
        out[:, 2] = centre_z - size[2] / 2
        return out

    def run(self, trackset: TrackSet, sequence: Sequence,
            base_boxes: Optional[Dict[str, BaseBox]] = None,
            on_frame: Optional[Callable[[int], None]] = None) -> TCOOutput:
        """TCO of every quasi-rigid track; ``base_boxes`` (``{track_id: BaseBox}``, e.g.
        :func:`~.gt_base_boxes.gt_base_boxes`) gives one box to some tracks, the others
        choose their base frame automatically."""
        base_boxes = base_boxes or {}
        rigid = [t for t in trackset if t.label in self.labels and len(t)]
        crop_set = TrackSet(trackset.sequence_name,
                            [Track(t.track_id, t.label, t.frame_idx,
                                   self._crop_boxes(t, base_boxes.get(t.track_id)), t.scores,
                                   t.source, validate=False) for t in rigid],
                            trackset.num_frames)
        crops = crop_track_points(crop_set, sequence, on_frame=on_frame)
        results, tracks = {}, []
        for t in trackset:
            if t.track_id not in crops:
                tracks.append(t)
                continue
            # the crop boxes share centre and heading with the track's: same box coordinates
            shapes = crops[t.track_id].points
            base = base_boxes.get(t.track_id)
            res = optimize_track_coherence(t.boxes_world, shapes,
                                           None if base is None else base.row,
                                           None if base is None else base.box, self.settings)
            results[t.track_id] = res
            tracks.append(Track(t.track_id, t.label, t.frame_idx, res.boxes, t.scores,
                                t.source))
        meta = dict(trackset.metainfo, tco=dict(self.settings.to_json(),
                                                given_boxes=len(base_boxes)))
        return TCOOutput(TrackSet(trackset.sequence_name, tracks, trackset.num_frames, meta),
                         results)

    def __call__(self, trackset: TrackSet, sequence: Sequence, **kwargs) -> TrackSet:
        """The TrackSet after TCO (``base_boxes=``, ``on_frame=`` as in :meth:`run`)."""
        return self.run(trackset, sequence, **kwargs).trackset
