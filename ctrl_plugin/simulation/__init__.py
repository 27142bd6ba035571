"""The simulator behind the benchmark: the synthetic LiDAR world (scenarios, meshes, a
ray-cast spinning LiDAR, world presets) and the simulated base detector (errors from what the
sensor sees, persistent false positives on static clutter, detector presets). Both write the
same formats as real data (:mod:`ctrl_plugin.sequences`)."""
from .generator import PRESETS as WORLD_PRESETS
from .generator import (
    SynthConfig,
    config_hash,
    generate_frames,
    generate_split,
    preset_config,
    sequence_name,
    sequence_up_to_date,
)
from .lidar import LidarConfig, Scan, scan
from .persistent_clutter import PersistentClutterConfig
from .scene import Agent, Road, StaticObject, WorldConfig
from .simulated_detector import (
    DEFAULT_PRESET,
    ClassErrorModel,
    SimulatedDetector,
    SimulatedDetectorConfig,
)
from .simulated_detector import PRESETS as DETECTOR_PRESETS
from .world import World

__all__ = ['WORLD_PRESETS', 'SynthConfig', 'config_hash', 'generate_frames', 'generate_split',
           'preset_config', 'sequence_name', 'sequence_up_to_date', 'LidarConfig', 'Scan',
           'scan', 'Agent', 'Road', 'StaticObject', 'World', 'WorldConfig',
           'PersistentClutterConfig', 'DEFAULT_PRESET', 'DETECTOR_PRESETS', 'ClassErrorModel',
           'SimulatedDetector', 'SimulatedDetectorConfig']
