"""Base detections: the simulated detector and readers of real mmdet3d predictions."""
from .mmdet3d_results import detections_from_results
from .simulated_detector import PRESETS, ClassErrorModel, SimulatedDetector, SimulatedDetectorConfig

__all__ = ['detections_from_results', 'PRESETS', 'ClassErrorModel', 'SimulatedDetector',
           'SimulatedDetectorConfig']
