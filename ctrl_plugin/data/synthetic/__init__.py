"""The synthetic LiDAR world: scenarios, meshes, a ray-cast spinning LiDAR, presets."""
from .generator import (PRESETS, SynthConfig, generate_frames, generate_split, sequence_up_to_date, config_hash,
                        sequence_name)
from .lidar import LidarConfig, Scan, scan
from .world import Agent, Road, StaticObject, World, WorldConfig

__all__ = ['PRESETS', 'SynthConfig', 'generate_frames', 'generate_split', 'sequence_name', 'sequence_up_to_date', 'config_hash',
           'LidarConfig', 'Scan', 'scan', 'Agent', 'Road', 'StaticObject', 'World',
           'WorldConfig']
