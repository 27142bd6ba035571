"""Track-centric data: the per-sequence track database (points of whole tracks)."""
from .builder import BuildStats, build_sequence_track_data
from .database import TIME_ENCODING_SCALE, TrackDatabase, TrackRecord, write_database
from .manifest import read_manifest

__all__ = ['BuildStats', 'build_sequence_track_data', 'TIME_ENCODING_SCALE', 'TrackDatabase',
           'TrackRecord', 'write_database', 'read_manifest']
