"""Detectors (``MODELS``)."""
from .track_refiner import TrackRefiner

__all__ = ['TrackRefiner']
