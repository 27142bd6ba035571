"""Read mmdet3d 1.x Waymo info pickles into :class:`Sequence` objects.

The input is the v2 layout written by mmdet3d's Waymo converter (``waymo_infos_{split}.pkl``):
``{'metainfo': {...}, 'data_list': [...]}`` where each frame info has

* ``sample_idx`` — int ``P FFF TTT``: split prefix, 3-digit file (context) index, 3-digit frame;
* ``timestamp`` — **microseconds** (Waymo's ``timestamp_micros``); values above 1e11 are taken
  as µs and converted to seconds, smaller values are taken as seconds already;
* ``ego2global`` — 4×4 ego → world pose; ``context_name`` (optional);
* ``lidar_points`` — ``{'lidar_path': '<sample_idx>.bin', 'num_pts_feats': 6}``; the ``.bin``
  holds float32 ``x, y, z, intensity, elongation, mask_index`` in the ego (vehicle) frame;
* ``instances`` — ``bbox_3d`` bottom-centre ``(x, y, z_bottom, l, w, h, heading)`` in the ego
  frame, ``bbox_label_3d`` (index into the metainfo ``categories``), ``num_lidar_pts`` and,
  when the converter ran with ``save_track_id``, ``track_id``.

Frames are grouped into sequences by ``context_name`` when present, else by
``sample_idx // 1000``; within a sequence they are sorted by timestamp.
"""
import os
from collections import defaultdict
from typing import Dict, List, Optional, Union
from typing import Sequence as Seq

import mmengine
import numpy as np

from ..structures import DEFAULT_CLASSES, FrameRecord, GTInstances, Sequence

WAYMO_POINT_COLUMNS = ['x', 'y', 'z', 'intensity', 'elongation', 'mask_index']
_MICROSECONDS_ABOVE = 1e11


def _classes(meta: dict) -> tuple:
    cats = meta.get('categories') or meta.get('classes')
    if isinstance(cats, dict):
        return tuple(name for name, _ in sorted(cats.items(), key=lambda kv: kv[1]))
    if cats:
        return tuple(cats)
    return DEFAULT_CLASSES


def read_waymo_infos(info_path: Union[str, os.PathLike], points_dir: Union[str, os.PathLike],
                     names: Optional[Seq[str]] = None) -> List[Sequence]:
    """Group an mmdet3d Waymo info file into sequences.

    Args:
        info_path: ``waymo_infos_{train,val}.pkl``.
        points_dir: directory holding the ``lidar_path`` files (e.g.
            ``data/waymo/kitti_format/training/velodyne``).
        names: keep only these sequence names (context names, or ``seg<file index>``).

    Returns:
        Sequences sorted by name; point paths are absolute, files are not opened here.

    Raises:
        FileNotFoundError: ``info_path`` missing.
        ValueError: a missing field (``<file>: data_list[i].<key>``) or a broken invariant
            (e.g. two frames with one timestamp in a context).
    """
    info_path = os.fspath(info_path)
    if not os.path.isfile(info_path):
        raise FileNotFoundError(f'Waymo info file {info_path} does not exist')
    content = mmengine.load(info_path)
    if not isinstance(content, dict) or 'data_list' not in content:
        raise ValueError(f'{info_path}: expected the mmdet3d v2 layout (metainfo, data_list)')
    meta = dict(content.get('metainfo', {}))
    classes = _classes(meta)
    groups: Dict[str, list] = defaultdict(list)
    for i, info in enumerate(content['data_list']):
        where = f'{info_path}: data_list[{i}]'
        for key in ('sample_idx', 'timestamp', 'ego2global', 'lidar_points'):
            if key not in info:
                raise ValueError(f'{where}: missing key {key!r}')
        name = info.get('context_name') or f'seg{int(info["sample_idx"]) // 1000:04d}'
        groups[str(name)].append((i, info))
    wanted = set(names) if names is not None else None
    sequences = []
    for name in sorted(groups):
        if wanted is not None and name not in wanted:
            continue
        items = sorted(groups[name], key=lambda it: float(it[1]['timestamp']))
        frames = []
        for pos, (i, info) in enumerate(items):
            where = f'{info_path}: data_list[{i}]'
            stamp = float(info['timestamp'])
            if stamp > _MICROSECONDS_ABOVE:
                stamp *= 1e-6
            lidar = info['lidar_points']
            if 'lidar_path' not in lidar:
                raise ValueError(f'{where}: missing key lidar_points.lidar_path')
            gt = None
            if 'instances' in info:
                gt = GTInstances.from_info(info['instances'], field=f'{where}.instances')
            frames.append(FrameRecord(pos, stamp, np.asarray(info['ego2global'], np.float64),
                                      os.path.join(os.fspath(points_dir),
                                                   lidar['lidar_path']),
                                      int(lidar.get('num_pts_feats', 6)), gt,
                                      int(info['sample_idx'])))
        try:
            seq = Sequence(name, frames, None, dict(
                classes=classes, point_columns=WAYMO_POINT_COLUMNS[:frames[0].num_pts_feats],
                source='waymo', info_file=os.path.abspath(info_path)))
        except ValueError as err:
            raise ValueError(f'{info_path}: {err}') from None
        sequences.append(seq)
    return sequences
