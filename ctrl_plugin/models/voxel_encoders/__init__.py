"""Voxel feature encoders and point-level glue (FSD's first stages)."""
from .dynamic_scatter_vfe import DynamicScatterVFE, VFEOutput
from .point_ops import PreVoxelized, pre_voxelize, voxel_to_point

__all__ = ['DynamicScatterVFE', 'VFEOutput', 'PreVoxelized', 'pre_voxelize', 'voxel_to_point']
