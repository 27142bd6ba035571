"""Pictures for people: BEV plots of points, GT and predictions; stacked track shapes."""
from .bev import plot_bev
from .shapes import ShapePanel, plot_track_shapes, stack_shapes

__all__ = ['plot_bev', 'ShapePanel', 'plot_track_shapes', 'stack_shapes']
