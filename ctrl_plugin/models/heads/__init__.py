"""Heads of the refiner (``MODELS``)."""
from .track_refine_head import RoiPairs, TrackRefineHead, group_points
from .track_temporal_context import TrackTemporalContext

__all__ = ['RoiPairs', 'TrackRefineHead', 'TrackTemporalContext', 'group_points']
