"""Sequence I/O: the project's own format, readers of mmdet3d Waymo infos and PandaSet,
neighbour frames, statistics, and the reader of mmdet3d prediction dumps."""
from .mmdet3d_results import detections_from_results
from .pandaset import PANDASET_LABEL_MAP, PandaSetReader
from .sequence_format import (
                              FrameData,
                              list_sequences,
                              read_sequence,
                              read_sequences,
                              write_sequence,
                              write_sequence_index,
)
from .waymo_infos import read_waymo_infos

__all__ = ['PANDASET_LABEL_MAP', 'PandaSetReader', 'FrameData', 'list_sequences',
           'read_sequence', 'read_sequences', 'write_sequence', 'write_sequence_index',
           'read_waymo_infos', 'detections_from_results']
