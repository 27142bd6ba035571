"""Documented containers: frames, sequences, GT instances, tracks (invariants checked)."""
from .detections import FrameDetections, SequenceDetections
from .instances import LEVEL_2_MAX_POINTS, GTInstances, difficulty_from_points
from .sequence import DEFAULT_CLASSES, FrameRecord, Sequence
from .track import FrameTracks, Track, TrackSet, TrackSource

__all__ = ['FrameDetections', 'SequenceDetections', 'LEVEL_2_MAX_POINTS', 'GTInstances',
           'difficulty_from_points', 'DEFAULT_CLASSES', 'FrameRecord', 'Sequence',
           'FrameTracks', 'Track', 'TrackSet', 'TrackSource']
