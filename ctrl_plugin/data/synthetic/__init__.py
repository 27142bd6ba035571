"""The synthetic LiDAR world: scenarios, meshes, a ray-cast spinning LiDAR, presets."""
from .generator import (
    PRESETS,
    SynthConfig,
    config_hash,
    generate_frames,
    generate_split,
    preset_config,
    sequence_name,
    sequence_up_to_date,
)
from .lidar import LidarConfig, Scan, scan
from .world import Agent, Road, StaticObject, World, WorldConfig

__all__ = ['PRESETS', 'SynthConfig', 'config_hash', 'generate_frames', 'generate_split',
           'preset_config', 'sequence_name', 'sequence_up_to_date', 'LidarConfig', 'Scan',
           'scan', 'Agent', 'Road', 'StaticObject', 'World', 'WorldConfig']
