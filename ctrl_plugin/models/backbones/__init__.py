"""Backbones (``MODELS``): the Sparse UNet shared by the refiner and FSD, and FSD's SIR."""
from .simple_sparse_unet import SimpleSparseUNet
from .sparse_instance_recognition import SIRBlock, SIROutput, SparseInstanceRecognition
from .track_sparse_unet import TrackSparseUNet, VoxelFeatures
from .voxelize import Voxels, voxelize

__all__ = ['SIRBlock', 'SIROutput', 'SparseInstanceRecognition', 'SimpleSparseUNet',
           'TrackSparseUNet', 'VoxelFeatures', 'Voxels', 'voxelize']
