"""Detectors (``MODELS``)."""
from .fsd import FSD
from .track_refiner import TrackRefiner

__all__ = ['FSD', 'TrackRefiner']
