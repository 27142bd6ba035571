"""Registered datasets (``DATASETS``) and track-sample transforms (``TRANSFORMS``)."""
from . import transforms
from .sequence_frame_dataset import SequenceFrameDataset
from .track_dataset import TrackDataset

__all__ = ['transforms', 'SequenceFrameDataset', 'TrackDataset']
