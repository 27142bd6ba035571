"""Registered datasets (``DATASETS``), samplers (``DATA_SAMPLERS``) and track-sample transforms
(``TRANSFORMS``)."""
from . import samplers, transforms
from .sequence_frame_dataset import SequenceFrameDataset
from .track_dataset import TrackDataset

__all__ = ['samplers', 'transforms', 'SequenceFrameDataset', 'TrackDataset']
