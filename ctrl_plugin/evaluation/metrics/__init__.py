"""Registered metrics (``METRICS``)."""
from .waymo_style_metric import WaymoStyleMetric

__all__ = ['WaymoStyleMetric']
