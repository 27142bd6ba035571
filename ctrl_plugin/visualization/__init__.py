"""Pictures for people: BEV plots of points, GT and predictions."""
from .bev import plot_bev

__all__ = ['plot_bev']
