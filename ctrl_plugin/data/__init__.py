"""Sequence readers and writers: the project's own format, mmdet3d Waymo infos, PandaSet."""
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
           'read_waymo_infos']
