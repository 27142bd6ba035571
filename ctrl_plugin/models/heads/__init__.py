"""Heads (``MODELS``): the refiner's, and FSD's segmentation / voting head."""
from .group_correction_head import (
    GroupCorrectionHead,
    RoIHeadOutput,
    corner_loss,
    decode_roi_deltas,
    encode_roi_deltas,
    roi_flip_target,
)
from .sparse_cluster_head import (
    ClusterHeadOutput,
    ClusterTargets,
    Proposals,
    SparseClusterHead,
    apply_direction_bins,
    decode_cluster_boxes,
    direction_bins,
    encode_cluster_boxes,
)
from .track_refine_head import RoiPairs, TrackRefineHead, group_points
from .track_temporal_context import TrackTemporalContext
from .vote_seg_head import SegOutput, SegTargets, VoteSegHead, decode_votes, encode_votes

__all__ = ['RoiPairs', 'TrackRefineHead', 'TrackTemporalContext', 'group_points', 'SegOutput',
           'SegTargets', 'VoteSegHead', 'decode_votes', 'encode_votes', 'ClusterHeadOutput',
           'ClusterTargets', 'Proposals', 'SparseClusterHead', 'decode_cluster_boxes',
           'direction_bins', 'apply_direction_bins',
           'encode_cluster_boxes', 'GroupCorrectionHead', 'RoIHeadOutput', 'corner_loss',
           'decode_roi_deltas', 'encode_roi_deltas', 'roi_flip_target']
