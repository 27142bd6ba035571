"""Data preprocessors (``MODELS``)."""
from .track_data_preprocessor import TrackDataPreprocessor

__all__ = ['TrackDataPreprocessor']
