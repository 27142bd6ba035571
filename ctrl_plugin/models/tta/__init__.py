"""Test-time augmentation of the refiner (``TrackTTAModel``)."""
from .track_tta_model import TrackTTAModel

__all__ = ['TrackTTAModel']
