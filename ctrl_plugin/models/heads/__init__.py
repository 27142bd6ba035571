"""Heads of the refiner (``MODELS``)."""
from .track_refine_head import RoiPairs, TrackRefineHead, group_points

__all__ = ['RoiPairs', 'TrackRefineHead', 'group_points']
