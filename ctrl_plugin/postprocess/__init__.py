"""Post-processing of tracks: the points-free baselines (temporal smoothing, rescoring), the
paper's post-processing (§3.4): empty-box removal, TCO (Track TTA's views are in
:mod:`ctrl_plugin.geometry.tta_views`, their merge in :mod:`ctrl_plugin.models.tta`), and
ours: headings pointed the way a track moves."""
from .box_points import EmptyRemoval, TrackCrops, crop_track_points, remove_empty_boxes
from .empty_box_remover import EmptyBoxRemover
from .gt_base_boxes import BaseBox, gt_base_boxes
from .heading_from_motion import HeadingFromMotion
from .motion_heading import (
    MotionHeading,
    WindowTravel,
    check_motion_settings,
    orient_by_motion,
    orient_trackset_by_motion,
    window_travel,
)
from .tco import TCOResult, TCOSettings, chamfer, optimize_track_coherence, register_shapes
from .temporal_smoothing import smooth_track, smooth_trackset
from .track_coherence_optimizer import TCOOutput, TrackCoherenceOptimizer
from .track_rescoring import (
    FEATURES,
    CrossFit,
    TrackRescorer,
    crossfit_rescore,
    observed_gt_iou,
    track_features,
    track_labels,
)

__all__ = ['smooth_track', 'smooth_trackset', 'FEATURES', 'TrackRescorer', 'CrossFit',
           'crossfit_rescore', 'track_features',
           'track_labels', 'observed_gt_iou', 'EmptyRemoval', 'TrackCrops',
           'crop_track_points', 'remove_empty_boxes', 'EmptyBoxRemover', 'BaseBox',
           'gt_base_boxes', 'TCOResult', 'TCOSettings', 'chamfer', 'optimize_track_coherence',
           'register_shapes', 'TCOOutput', 'TrackCoherenceOptimizer', 'HeadingFromMotion',
           'MotionHeading', 'check_motion_settings', 'orient_by_motion',
           'orient_trackset_by_motion', 'WindowTravel', 'window_travel']
