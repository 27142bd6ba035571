"""ctrl_plugin: CTRL ("Once Detected, Never Lost", ICCV 2023) for MMDetection3D 1.x.

Importing the package applies the stack's compatibility fixes (:mod:`ctrl_plugin.compat`) and
registers every module into mmdet3d's registries (scope ``mmdet3d``), so a config only needs
``custom_imports = dict(imports=['ctrl_plugin'], allow_failed_imports=False)``.
"""
from . import compat

compat.apply_all()

from . import (  # noqa: E402
    datasets,
    engine,
    evaluation,
    geometry,
    models,
    postprocess,
    sequences,
    simulation,
    structures,
    track_database,
    tracking,
    visualization,
)
from .datasets import SequenceFrameDataset, TrackDataset  # noqa: E402
from .evaluation import WaymoStyleMetric  # noqa: E402
from .tracking import BidirectionalImmortalTracker, BidirectionalTrackingHook  # noqa: E402
from .version import __version__  # noqa: E402

__all__ = ['compat', 'datasets', 'engine', 'evaluation', 'geometry', 'models', 'postprocess',
           'sequences', 'simulation', 'structures', 'track_database', 'tracking',
           'visualization', 'SequenceFrameDataset',
           'TrackDataset', 'WaymoStyleMetric', 'BidirectionalImmortalTracker',
           'BidirectionalTrackingHook', '__version__']
