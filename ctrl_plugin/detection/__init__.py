"""Base detections: the simulated detector and readers of real mmdet3d predictions."""
from .mmdet3d_results import detections_from_results
from .persistent_clutter import PersistentClutterConfig
from .simulated_detector import (
    DEFAULT_PRESET,
    PRESETS,
    ClassErrorModel,
    SimulatedDetector,
    SimulatedDetectorConfig,
)

__all__ = ['detections_from_results', 'DEFAULT_PRESET', 'PersistentClutterConfig', 'PRESETS',
           'ClassErrorModel', 'SimulatedDetector',
           'SimulatedDetectorConfig']
