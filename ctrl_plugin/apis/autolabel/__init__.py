"""The auto-labeller: settings, run layout, detector sources, stages with one keyed resume,
training of missing models, refinement, exports and the report."""
from .labeler import AutoLabeler, AutoLabelResult
from .layout import RunLayout
from .records import StageSummary
from .settings import AutoLabelSettings, ExportSettings, ProposalSettings, RefinerSettings
from .sources import DETECTOR_SOURCES, DetectorSource, build_detector_source

__all__ = ['AutoLabeler', 'AutoLabelResult', 'RunLayout', 'StageSummary', 'AutoLabelSettings',
           'ExportSettings', 'ProposalSettings', 'RefinerSettings', 'DETECTOR_SOURCES',
           'DetectorSource', 'build_detector_source']
