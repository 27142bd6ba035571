"""Models of the refiner: backbone, head, detector, preprocessor, task modules, TTA."""
from . import task_modules
from .any_batch_norm import AnyBatchNorm1d
from .backbones import TrackSparseUNet
from .data_preprocessors import TrackDataPreprocessor
from .detectors import TrackRefiner
from .heads import TrackRefineHead
from .task_modules import ObjectCentricAssigner, TrackCentricAssigner
from .tta import TrackTTAModel
from .voxel_encoders import DynamicScatterVFE

__all__ = ['task_modules', 'AnyBatchNorm1d', 'TrackSparseUNet',
           'TrackDataPreprocessor', 'TrackRefiner',
           'TrackRefineHead', 'ObjectCentricAssigner', 'TrackCentricAssigner', 'TrackTTAModel',
           'DynamicScatterVFE']
