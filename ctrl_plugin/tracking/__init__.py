"""Bidirectional immortal tracking: motion model, association, tracker, hook."""
from ..geometry.nms import nms_bev
from .association import Association, associate
from .bidirectional_immortal_tracker import (
                                             BidirectionalImmortalTracker,
                                             FrameUpdate,
                                             track_sequence,
)
from .bidirectional_tracking_hook import BidirectionalTrackingHook
from .motion_model import BatchedCVFilter, MotionModelConfig, make_filter
from .options import AssociationOptions, ExtensionOptions, FillingOptions
from .settings import OFFLINE_SETTINGS, PAPER_SETTINGS, URBAN_SETTINGS

__all__ = ['Association', 'associate', 'nms_bev', 'BidirectionalImmortalTracker', 'FrameUpdate',
           'track_sequence', 'BidirectionalTrackingHook', 'BatchedCVFilter', 'MotionModelConfig',
           'make_filter', 'OFFLINE_SETTINGS', 'PAPER_SETTINGS', 'URBAN_SETTINGS',
           'AssociationOptions', 'FillingOptions', 'ExtensionOptions']
