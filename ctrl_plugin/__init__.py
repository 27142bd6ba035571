"""ctrl_plugin: CTRL ("Once Detected, Never Lost", ICCV 2023) for MMDetection3D 1.x.

Importing the package applies the stack's compatibility fixes (:mod:`ctrl_plugin.compat`) and
registers every module into mmdet3d's registries (scope ``mmdet3d``), so a config only needs
``custom_imports = dict(imports=['ctrl_plugin'], allow_failed_imports=False)``.
"""
from . import compat

compat.apply_all()

from . import (  # noqa: E402
           data,
           detection,
           engine,
           evaluation,
           geometry,
           models,
           postprocess,
           structures,
           trackdata,
           tracking,  # noqa: E402
)
from .datasets import SequenceFrameDataset, TrackDataset  # noqa: E402
from .evaluation import WaymoStyleMetric  # noqa: E402
from .tracking import BidirectionalImmortalTracker, BidirectionalTrackingHook  # noqa: E402

__version__ = '0.1.0'

__all__ = ['apis', 'compat', 'data', 'detection', 'engine', 'evaluation', 'geometry', 'models',
           'postprocess', 'structures', 'trackdata', 'tracking', 'SequenceFrameDataset',
           'TrackDataset', 'WaymoStyleMetric', 'BidirectionalImmortalTracker',
           'BidirectionalTrackingHook', '__version__']
