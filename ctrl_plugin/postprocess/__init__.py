"""Post-processing of tracks: the points-free baselines (temporal smoothing, rescoring)."""
from .temporal_smoothing import smooth_track, smooth_trackset
from .track_rescoring import (
    FEATURES,
    TrackRescorer,
    observed_gt_iou,
    track_features,
    track_labels,
)

__all__ = ['smooth_track', 'smooth_trackset', 'FEATURES', 'TrackRescorer', 'track_features',
           'track_labels', 'observed_gt_iou']
