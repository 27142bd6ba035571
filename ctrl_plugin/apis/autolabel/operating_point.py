"""Labels at an operating point: per-class score thresholds for the exports.

A tracker's output "keeps everything" down to near-zero scores (extended boxes of objects that
left, tracks of false positives): good for AP, not for a person or a detector trained on the
labels. The operating point is, per class, the score cutoff at which the labels' MOTA is best
(the official MOT walk, :func:`~ctrl_plugin.evaluation.functional.evaluate_mot`, class IoU
thresholds 0.7 / 0.5 / 0.5) — chosen on a labelled split (val), stored as JSON beside the
models, and applied to the exports of every later run. The full, unthresholded labels stay in
``final/`` (TrackSets) and ``infos_all.pkl``.

File layout (``operating_point.json``)::

    {"thresholds": {"Car": 0.43, ...}, "metric": "best MOTA", "mota": {"Car": 0.96, ...},
     "chosen_on": {"seq_root": ..., "out_dir": ..., "sequences": [...]}}
"""
import json
import os
from typing import Dict, List, Optional

import numpy as np

from ...structures import DEFAULT_CLASSES, Sequence, TrackSet
from ...utils.io import atomic_write


def choose_operating_point(sequences: List[Sequence], tracksets: List[TrackSet],
                           chosen_on: dict, classes=DEFAULT_CLASSES) -> dict:
    """Per class, the cutoff of best MOTA of ``tracksets`` (world frame) against the GT of
    ``sequences`` (every frame labelled); classes without GT get no threshold (0)."""
    from ...evaluation.functional import evaluate_mot, gt_eval_set, trackset_eval_set
    mot = evaluate_mot(gt_eval_set(sequences), trackset_eval_set(sequences, tracksets),
                       classes=classes)
    thresholds = {c: float(mot[c].cutoff) if c in mot else 0.0 for c in classes}
    return dict(thresholds=thresholds, metric='best MOTA',
                mota={c: float(mot[c].mota) for c in classes if c in mot},
                chosen_on=chosen_on)


def write_operating_point(path: str, point: dict) -> str:
    """Write ``point`` as JSON at ``path`` (atomically)."""
    with atomic_write(path, 'w') as fh:
        json.dump(point, fh, indent=1)
    return path


def read_operating_point(path: str) -> dict:
    """The operating point stored at ``path``; ``ValueError`` naming the file and field for
    a malformed one (a threshold outside [0, 1], an unknown class is kept as written)."""
    try:
        with open(path) as fh:
            point = json.load(fh)
    except ValueError as err:
        raise ValueError(f'operating point {path}: not JSON ({err})') from err
    th = point.get('thresholds') if isinstance(point, dict) else None
    if not isinstance(th, dict):
        raise ValueError(f'operating point {path}: missing "thresholds" {{class: score}}')
    bad = {c: v for c, v in th.items() if not isinstance(v, (int, float)) or not 0 <= v <= 1}
    if bad:
        raise ValueError(f'operating point {path}: thresholds must be scores in [0, 1], got '
                         f'{bad}')
    return point


def apply_operating_point(trackset: TrackSet, thresholds: Optional[Dict[str, float]],
                          classes=DEFAULT_CLASSES) -> TrackSet:
    """``trackset`` without the boxes scored below their class's threshold (tracks left with
    no box are dropped); ``thresholds`` None: unchanged."""
    if not thresholds:
        return trackset
    from ...structures import Track
    kept = []
    for t in trackset:
        cut = float(thresholds.get(classes[t.label], 0.0))
        keep = np.asarray(t.scores) >= cut
        if keep.all():
            kept.append(t)
        elif keep.any():
            kept.append(Track(t.track_id, t.label, t.frame_idx[keep], t.boxes_world[keep],
                              t.scores[keep], t.source[keep]))
    return TrackSet(trackset.sequence_name, kept, trackset.num_frames,
                    dict(trackset.metainfo, operating_point=dict(thresholds)))


def describe(point: Optional[dict], path: Optional[str]) -> str:
    """One sentence for the report: the thresholds and where they came from."""
    if point is None:
        return ('No operating point: every box is exported (set export.operating_point to a '
                'file path; a run with GT chooses and writes it).' if not path else
                f'No operating point: {path} does not exist and the sequences have no GT to '
                'choose one; every box is exported.')
    th = ', '.join(f'{c} ≥ {v:.2f}' for c, v in point['thresholds'].items())
    src = point.get('chosen_on', {})
    return (f"Operating point ({point.get('metric', 'best MOTA')}, {os.path.basename(path)}): "
            f"{th}; chosen on {src.get('seq_root', '?')} ({len(src.get('sequences', []))} "
            'sequence(s)). The full set of boxes: final/ and infos_all.pkl.')
