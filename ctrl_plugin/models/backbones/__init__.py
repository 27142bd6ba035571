"""Backbones of the refiner (``MODELS``)."""
from .track_sparse_unet import TrackSparseUNet
from .voxelize import Voxels, voxelize

__all__ = ['TrackSparseUNet', 'Voxels', 'voxelize']
