"""Voxel feature encoders (FSD's first stage)."""
from .dynamic_scatter_vfe import DynamicScatterVFE, VFEOutput

__all__ = ['DynamicScatterVFE', 'VFEOutput']
