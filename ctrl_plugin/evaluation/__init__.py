"""Evaluation: Waymo-style detection, MOT and inspection metrics (pure code in functional/)."""
from . import functional
from .metrics import WaymoStyleMetric

__all__ = ['functional', 'WaymoStyleMetric']
