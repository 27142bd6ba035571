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
        k: pose-graph neighbours before/after each frame (paper 10).
        min_points: frames need more than this many points (paper 60).
        height_margin: metres added to box heights for cropping (paper 1).
        margin_below: the part of it below the box bottom (0: all on top, see
            :class:`~.tco.TCOSettings`).
        xy_margin: metres added to box lengths and widths for cropping (paper 0).
        max_correspondence: ICP correspondence distance, metres (paper 2).
        icp_iterations: ICP iterations per edge (at most).
        icp_tolerance: relative ICP convergence tolerance.
        max_shape_points: subsample shapes to at most this many points (0: off).
        voxel_size: voxel down-sampling of the shapes before registration, metres (0: off).
        edge_prune_threshold: open3d loop-closure pruning threshold.
        align_sizes: align every size of a track to its base box.
        max_translation: metres, larger box corrections are rejected (ours).
        max_rotation: radians, larger heading corrections are rejected (ours).
        anchor: ``'median'`` (ours) or ``'base'`` (paper), see :class:`~.tco.TCOSettings`.
        icp: ``'point_to_point'`` (paper), ``'point_to_plane'`` or ``'generalized'``.
        reference_gate: also gate on the Chamfer distance to the reference shape (ours).
        crop_margin: metres added to length, width and height of the (largest) box when the
            points are first cropped, so a given base box that sits beside the track's box
            still gets all its points (the exact crop is done in box coordinates).
    """

    def __init__(self, *, classes: Seq[str] = ('Car', 'Cyclist'),
                 class_names: Seq[str] = CLASSES, k: int = 10, min_points: int = 60,
                 height_margin: float = 1.0, margin_below: float = 0.0,
                 xy_margin: float = 0.0,
                 max_correspondence: float = 2.0, icp_iterations: int = 30,
                 icp_tolerance: float = 1e-4, max_shape_points: int = 512,
                 voxel_size: float = 0.3,
                 edge_prune_threshold: float = 0.25, align_sizes: bool = True,
                 max_translation: float = 0.5, max_rotation: float = 0.15,
                 anchor: str = 'median', icp: str = 'point_to_point',
                 reference_gate: bool = False,
                 crop_margin: float = 1.0) -> None:
        unknown = set(classes) - set(class_names)
        if unknown:
            raise ValueError(f'TrackCoherenceOptimizer: classes {sorted(unknown)} not in '
                             f'class_names {list(class_names)}')
        self.labels = {list(class_names).index(c) for c in classes}
        self.settings = TCOSettings(k=k, min_points=min_points, height_margin=height_margin,
                                    margin_below=margin_below, xy_margin=xy_margin,
                                    max_correspondence=max_correspondence,
                                    icp_iterations=icp_iterations, icp_tolerance=icp_tolerance,
                                    max_shape_points=max_shape_points, voxel_size=voxel_size,
                                    edge_prune_threshold=edge_prune_threshold,
                                    align_sizes=align_sizes,
                                    max_translation=max_translation, max_rotation=max_rotation,
                                    anchor=anchor, icp=icp, reference_gate=reference_gate)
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
        meta = dict(trackset.metainfo, tco=dict(self.settings.__dict__,
                                                given_boxes=len(base_boxes)))
        return TCOOutput(TrackSet(trackset.sequence_name, tracks, trackset.num_frames, meta),
                         results)

    def __call__(self, trackset: TrackSet, sequence: Sequence, **kwargs) -> TrackSet:
        """The TrackSet after TCO (``base_boxes=``, ``on_frame=`` as in :meth:`run`)."""
        return self.run(trackset, sequence, **kwargs).trackset
