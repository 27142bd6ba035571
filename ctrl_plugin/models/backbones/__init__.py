"""Backbones (``MODELS``): the refiner's Sparse UNet and FSD's SIR."""
from .sparse_instance_recognition import SIRBlock, SIROutput, SparseInstanceRecognition
from .track_sparse_unet import TrackSparseUNet
from .voxelize import Voxels, voxelize

__all__ = ['SIRBlock', 'SIROutput', 'SparseInstanceRecognition', 'TrackSparseUNet', 'Voxels',
           'voxelize']
