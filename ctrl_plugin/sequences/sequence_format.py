"""The project's own sequence format: one directory per sequence, mmdet3d v2 info style.

Layout (``<root>/<name>/``)::

    sequence.pkl          {'metainfo': {...}, 'data_list': [frame info, ...]}
    points/000000.bin     float32 (N, C) per frame, ego frame, C = len(point_columns)

A frame info is the mmdet3d v2 dict mmdet3d users know: ``sample_idx``, ``frame_idx``,
``timestamp`` (seconds), ``ego2global`` (4×4 ego → world), ``lidar_points`` =
``{'lidar_path': 'points/000000.bin', 'num_pts_feats': C, 'num_points': N}`` (path relative
to the sequence directory, or absolute; ``num_points`` is ours, checked when the points are
read), ``sequence_name`` and, for labelled frames, ``instances`` (list of
``bbox_3d`` (bottom-z LiDAR box, ego frame), ``bbox_label_3d``, ``track_id``, ``num_lidar_pts``,
``difficulty``). ``metainfo`` holds ``classes``, ``point_columns``, ``source``,
``sequence_name`` and ``format_version``.

A sequence is written into a temporary directory and swapped in only when complete, so an
error on bad input leaves whatever was there before untouched.
"""
import os
from dataclasses import replace
from typing import Iterable, List, NamedTuple, Optional, Union

import mmengine
import numpy as np

from ..structures import FrameRecord, GTInstances, Sequence
from ..utils.io import atomic_directory

INFO_FILE = 'sequence.pkl'
FORMAT_VERSION = 1
PathLike = Union[str, os.PathLike]


class FrameData(NamedTuple):
    """What a writer needs for one frame (ego frame data).

    Attributes:
        timestamp: seconds.
        ego2world: ``(4, 4)`` pose.
        points: float32 ``(N, C)`` ego-frame points, ``x, y, z, intensity, …``.
        gt: :class:`GTInstances` in the ego frame, or None if unlabelled.
        sample_idx: the source's id for the frame.
    """

    timestamp: float
    ego2world: np.ndarray
    points: np.ndarray
    gt: Optional[GTInstances] = None
    sample_idx: Union[int, str, None] = None


def frame_info(seq: Sequence, i: int) -> dict:
    """The mmdet3d v2 info dict of frame ``i`` (see module docstring)."""
    frame = seq.frames[i]
    info = dict(sample_idx=frame.sample_idx, frame_idx=frame.frame_idx,
                timestamp=float(frame.timestamp), ego2global=frame.ego2world.tolist(),
                sequence_name=seq.name,
                lidar_points=dict(lidar_path=frame.lidar_path,
                                  num_pts_feats=int(frame.num_pts_feats)))
    if frame.num_points is not None:
        info['lidar_points']['num_points'] = int(frame.num_points)
    if frame.gt is not None:
        info['instances'] = frame.gt.to_info()
    return info


def write_sequence(out_root: PathLike, name: str, frames: Iterable[FrameData],
                   metainfo: Optional[dict] = None) -> Sequence:
    """Write one sequence atomically under ``out_root/name`` and return it (read back).

    Args:
        out_root: directory holding sequences.
        name: sequence name (directory name).
        frames: time-ordered :class:`FrameData`; consumed one at a time (memory bounded).
        metainfo: ``classes`` and ``point_columns`` at least; ``source`` recommended.

    Raises:
        ValueError: bad points (not float ``(N, C≥4)``, NaN, column count changing between
            frames) or any :class:`Sequence` invariant, naming the frame and field. Nothing is
            left behind and an existing ``out_root/name`` is kept.
    """
    metainfo = dict(metainfo or {})
    final = os.path.join(os.fspath(out_root), name)
    with atomic_directory(final) as tmp:
        os.makedirs(os.path.join(tmp, 'points'))
        records: List[FrameRecord] = []
        columns = None
        for i, data in enumerate(frames):
            where = f'sequence {name!r}: frames[{i}].points'
            pts = np.asarray(data.points)
            if pts.ndim != 2 or pts.shape[1] < 4:
                raise ValueError(f'{where}: expected (N, C>=4) x, y, z, intensity…, got '
                                 f'shape {pts.shape}')
            if columns is None:
                columns = pts.shape[1]
            elif pts.shape[1] != columns:
                raise ValueError(f'{where}: {pts.shape[1]} columns, earlier frames had '
                                 f'{columns}')
            pts = pts.astype(np.float32, copy=False)
            if not np.isfinite(pts).all():
                raise ValueError(f'{where}: contains NaN or inf values')
            rel = os.path.join('points', f'{i:06d}.bin')
            pts.tofile(os.path.join(tmp, rel))
            records.append(FrameRecord(i, float(data.timestamp), data.ego2world, rel,
                                       columns, data.gt, data.sample_idx, len(pts)))
        metainfo.setdefault('point_columns', ['x', 'y', 'z', 'intensity'][:columns or 4]
                            + [f'f{k}' for k in range(4, columns or 4)])
        seq = Sequence(name, records, tmp, metainfo)
        dump_index(seq, tmp)
        written = read_sequence(tmp)  # what a reader would refuse is not written
    return replace(written, root=final)


def write_sequence_index(seq: Sequence, out_root: PathLike) -> Sequence:
    """Write only ``sequence.pkl`` for ``seq`` (its point files are referenced by absolute
    path, not copied) under ``out_root/seq.name``, atomically; return it read back."""
    frames = []
    for i, frame in enumerate(seq.frames):
        frames.append(FrameRecord(frame.frame_idx, frame.timestamp, frame.ego2world,
                                  os.path.abspath(seq.point_path(i)), frame.num_pts_feats,
                                  frame.gt, frame.sample_idx, frame.num_points))
    final = os.path.join(os.fspath(out_root), seq.name)
    with atomic_directory(final) as tmp:
        dump_index(Sequence(seq.name, frames, tmp, seq.metainfo), tmp)
        written = read_sequence(tmp)  # what a reader would refuse is not written
    return replace(written, root=final)


def dump_index(seq: Sequence, directory: str, infos: Optional[List[dict]] = None) -> None:
    """Write ``directory/sequence.pkl`` of ``seq`` (its frame infos, or ``infos`` when given,
    e.g. with extra per-instance keys)."""
    meta = dict(seq.metainfo, sequence_name=seq.name, format_version=FORMAT_VERSION)
    meta['classes'] = list(meta['classes'])
    if infos is None:
        infos = [frame_info(seq, i) for i in range(len(seq))]
    mmengine.dump(dict(metainfo=meta, data_list=infos), os.path.join(directory, INFO_FILE))


def read_sequence(path: PathLike) -> Sequence:
    """Read the sequence stored in directory ``path`` (point files are loaded lazily).

    Raises:
        FileNotFoundError: no ``sequence.pkl`` in ``path``.
        ValueError: a missing or invalid field, named as ``<file>: data_list[i].<key>``.
    """
    path = os.fspath(path)
    info_path = os.path.join(path, INFO_FILE)
    if not os.path.isfile(info_path):
        raise FileNotFoundError(f'{info_path}: no sequence info file (is {path} a sequence '
                                'directory written by ctrl_plugin?)')
    try:
        content = mmengine.load(info_path)
    except Exception as err:  # pickle raises several types for a damaged file
        raise ValueError(f'{info_path}: unreadable (truncated or not a pickle written by '
                         f'ctrl_plugin): {err!r}') from err
    if not isinstance(content, dict) or not isinstance(content.get('data_list'), list):
        raise ValueError(f'{info_path}: expected a dict with metainfo and a data_list list')
    meta = content.get('metainfo') or {}
    if not isinstance(meta, dict):
        raise ValueError(f'{info_path}: metainfo: expected a dict, got {type(meta).__name__}')
    meta = dict(meta)
    name = meta.get('sequence_name', os.path.basename(os.path.normpath(path)))
    frames = [_frame_record(info, i, f'{info_path}: data_list[{i}]')
              for i, info in enumerate(content['data_list'])]
    classes = meta.get('classes')
    if isinstance(classes, (list, tuple)):
        for i, frame in enumerate(frames):
            bad = np.nonzero(frame.gt.labels >= len(classes))[0] if frame.gt is not None else []
            if len(bad):
                j = int(bad[0])
                raise ValueError(f'{info_path}: data_list[{i}].instances[{j}].bbox_label_3d: '
                                 f'{int(frame.gt.labels[j])} is outside the sequence\'s '
                                 f'{len(classes)} classes {list(classes)}')
    try:
        return Sequence(name, frames, path, meta)
    except ValueError as err:
        raise ValueError(f'{info_path}: {err}') from None


def _frame_record(info, i: int, where: str) -> FrameRecord:
    """One frame info dict → :class:`FrameRecord`; every bad value names ``where.<key>``."""
    if not isinstance(info, dict):
        raise ValueError(f'{where}: expected a frame info dict, got {type(info).__name__}')
    for key in ('timestamp', 'ego2global', 'lidar_points'):
        if key not in info:
            raise ValueError(f'{where}: missing key {key!r}')
    lidar = info['lidar_points']
    if not isinstance(lidar, dict) or 'lidar_path' not in lidar:
        raise ValueError(f'{where}.lidar_points: expected a dict with lidar_path')

    def number(value, key, kind=float):
        try:
            out = kind(value)
        except (TypeError, ValueError):
            raise ValueError(f'{where}.{key}: expected a number, got {value!r}') from None
        if kind is int and out != value:
            raise ValueError(f'{where}.{key}: expected an integer, got {value!r}')
        return out

    stamp = number(info['timestamp'], 'timestamp')
    try:
        pose = np.asarray(info['ego2global'], dtype=np.float64)
    except (TypeError, ValueError):
        pose = None
    if pose is None or pose.shape != (4, 4):
        raise ValueError(f'{where}.ego2global: expected a 4x4 matrix of numbers, got '
                         f'{info["ego2global"]!r:.80}')
    num_points = lidar.get('num_points')
    gt = None
    if 'instances' in info:
        gt = GTInstances.from_info(info['instances'], field=f'{where}.instances')
    return FrameRecord(number(info.get('frame_idx', i), 'frame_idx', int), stamp, pose,
                       str(lidar['lidar_path']),
                       number(lidar.get('num_pts_feats', 4), 'lidar_points.num_pts_feats', int),
                       gt, info.get('sample_idx'),
                       None if num_points is None else number(num_points,
                                                              'lidar_points.num_points', int))


def list_sequences(root: PathLike) -> List[str]:
    """Sorted names of the sequence directories directly under ``root`` (hidden directories,
    such as the temporary and ``.old`` ones of an interrupted atomic write, are not
    sequences)."""
    root = os.fspath(root)
    if not os.path.isdir(root):
        raise FileNotFoundError(f'sequence root {root} does not exist')
    return sorted(d for d in os.listdir(root) if not d.startswith('.')
                  and os.path.isfile(os.path.join(root, d, INFO_FILE)))


def read_sequences(root: PathLike) -> List[Sequence]:
    """Every sequence under ``root``, sorted by name."""
    return [read_sequence(os.path.join(os.fspath(root), n)) for n in list_sequences(root)]
