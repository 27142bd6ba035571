"""Registered mmdet3d datasets (``DATASETS``)."""
from .sequence_frame_dataset import SequenceFrameDataset

__all__ = ['SequenceFrameDataset']
