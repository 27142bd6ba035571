"""Registered metrics (``METRICS``)."""
from .track_refine_metric import TrackRefineMetric
from .waymo_style_metric import WaymoStyleMetric

__all__ = ['TrackRefineMetric', 'WaymoStyleMetric']
