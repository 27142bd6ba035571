"""Interchange export of an :class:`EvalSet` to ``.npz`` (and back) for other tools.

Arrays, all of equal length ``K``: ``frame_id`` int64 (unique across the file),
``sequence_id`` int64, ``box`` float64 ``(K, 7)`` as Waymo
``[cx, cy, cz_centre, length, width, height, heading]``, ``cls`` int64 in Waymo numbering
(1 vehicle, 2 pedestrian, 4 cyclist), ``score`` float64, ``track_id`` int64, ``num_points``
int64 (GT; ``-1`` for predictions), ``difficulty`` int64. The file also stores
``frame_keys`` (``sequence name`` and ``frame_idx`` of every frame id) so the set round-trips.
"""
import os

import numpy as np

from ...geometry import center_to_bottom, lidar_to_waymo
from ...utils.io import atomic_write, write_npz
from .eval_set import EvalSet

WAYMO_CLASS_IDS = np.array([1, 2, 4])  # Car, Pedestrian, Cyclist → Waymo type


def export_npz(eval_set: EvalSet, path: str, meta: dict = None, columns: dict = None) -> str:
    """Write ``eval_set`` to ``path`` (atomically) and return the path; ``meta`` (JSON-able,
    e.g. the labels' provenance) is stored as the JSON string member ``meta``; ``columns``:
    more per-box ``(K,)`` arrays in the set's box order (e.g. ``proposal_score``)."""
    import json
    keys = sorted(eval_set.frame_keys)
    extra = {} if meta is None else dict(meta=np.array(json.dumps(meta, sort_keys=True)))
    for name, col in (columns or {}).items():
        col = np.asarray(col)
        if col.shape != (len(eval_set.scores),):
            raise ValueError(f'export_npz: column {name!r} has shape {col.shape}, expected '
                             f'({len(eval_set.scores)},)')
        extra[name] = col
    with atomic_write(path, 'wb') as fh:
        write_npz(fh, **extra, frame_id=eval_set.frame_id, sequence_id=eval_set.sequence_id,
                  box=lidar_to_waymo(eval_set.boxes), cls=WAYMO_CLASS_IDS[eval_set.labels],
                  score=eval_set.scores, track_id=eval_set.track_ids,
                  num_points=eval_set.num_points, difficulty=eval_set.difficulty,
                  frame_key_id=np.array(keys, np.int64),
                  frame_key_sequence=np.array([eval_set.frame_keys[k][0] for k in keys], str),
                  frame_key_index=np.array([eval_set.frame_keys[k][1] for k in keys], np.int64))
    return os.fspath(path)


def load_npz(path: str) -> EvalSet:
    """Read a file written by :func:`export_npz` back into an :class:`EvalSet`."""
    data = np.load(path, allow_pickle=False)
    lookup = {int(c): i for i, c in enumerate(WAYMO_CLASS_IDS)}
    try:
        labels = np.array([lookup[int(c)] for c in data['cls']], np.int64)
    except KeyError as err:
        raise ValueError(f'{path}: cls: unknown Waymo class id {err}') from None
    keys = {int(i): (str(s), int(f)) for i, s, f in zip(
        data['frame_key_id'], data['frame_key_sequence'], data['frame_key_index'])}
    return EvalSet(data['frame_id'].astype(np.int64), center_to_bottom(data['box']), labels,
                   data['score'].astype(np.float64), data['track_id'].astype(np.int64),
                   data['num_points'].astype(np.int64), data['difficulty'].astype(np.int64),
                   data['sequence_id'].astype(np.int64), keys)
