"""Detector sources of the auto-labeller (registered in :data:`DETECTOR_SOURCES`)."""
from .base import DetectorSource
from .directory_source import DirectorySource
from .mmdet3d_source import Mmdet3dSource
from .registry import DETECTOR_SOURCES, build_detector_source
from .results_source import ResultsSource
from .simulated_source import SimulatedSource

__all__ = ['DETECTOR_SOURCES', 'build_detector_source', 'DetectorSource', 'DirectorySource',
           'Mmdet3dSource', 'ResultsSource', 'SimulatedSource']
