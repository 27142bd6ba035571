"""Track-sample transforms (``TRANSFORMS``) and the batch collate function."""
from .assign_track_targets import AssignTrackTargets
from .load_neighbour_frames import LoadNeighbourFrames
from .pack_track_inputs import PackTrackInputs, collate_track_views, collate_tracks
from .random_half_turn import RandomHalfTurn
from .track_global_rot_scale_trans import (
                                           TrackGlobalRotScaleTrans,
                                           invert_rot_scale_trans,
                                           rot_scale_trans,
)
from .track_point_sample import TrackPointSample
from .track_proposal_jitter import TrackProposalJitter
from .track_random_flip import TrackRandomFlip, flip
from .track_tta_view import TrackTTAView

__all__ = ['AssignTrackTargets', 'LoadNeighbourFrames', 'PackTrackInputs', 'collate_tracks',
           'collate_track_views', 'RandomHalfTurn',
           'TrackGlobalRotScaleTrans', 'invert_rot_scale_trans', 'rot_scale_trans',
           'TrackPointSample', 'TrackProposalJitter', 'TrackRandomFlip', 'flip', 'TrackTTAView']
