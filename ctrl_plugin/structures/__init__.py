"""Documented containers: frames, sequences, GT instances, tracks (invariants checked)."""
from .det3d_samples import trackset_to_det3d_samples
from .detections import FrameDetections, SequenceDetections, check_detections_match
from .instances import LEVEL_2_MAX_POINTS, GTInstances, difficulty_from_points
from .sequence import DEFAULT_CLASSES, FrameRecord, Sequence
from .track import FrameTracks, Track, TrackSet, TrackSource, check_trackset_match

__all__ = ['FrameDetections', 'SequenceDetections', 'check_detections_match',
           'LEVEL_2_MAX_POINTS', 'GTInstances', 'difficulty_from_points', 'DEFAULT_CLASSES',
           'FrameRecord', 'Sequence', 'FrameTracks', 'Track', 'TrackSet', 'TrackSource',
           'check_trackset_match', 'trackset_to_det3d_samples']
