"""One ground-truth box per predicted track: the semi-automatic setting of TCO (paper Table
"TCO", "one ground-truth box is given to a track").

Pure numpy. A human annotator would label one clear frame of each real object; we simulate
that from the GT of the sequence: a predicted track is matched to the GT track (same class)
that it overlaps with 3D IoU ≥ ``min_iou`` in the most frames (ties: the higher mean IoU);
the given box is that GT track's box, in a frame the predicted track also covers, with the
most LiDAR points (ties: the earliest). Tracks that match no GT track (false positives: an
annotator would not label them) get no box — TCO runs on them in its automatic mode.
"""
from collections import defaultdict
from typing import Dict, NamedTuple

import numpy as np

from ..geometry import ego_to_world_boxes, iou_3d
from ..structures import Sequence, TrackSet


class BaseBox(NamedTuple):
    """The box given to one track."""

    row: int              #: row of the track (its frame) that the box replaces
    box: np.ndarray       #: ``(7,)`` float64 world box ``(x, y, z_bottom, l, w, h, yaw)``
    gt_track_id: str      #: the GT object it comes from
    num_points: int       #: LiDAR points of the GT box (-1 unknown)


def gt_base_boxes(trackset: TrackSet, sequence: Sequence,
                  min_iou: float = 0.5) -> Dict[str, BaseBox]:
    """``{track_id: BaseBox}`` for the tracks of ``trackset`` that match a GT track (see the
    module doc); track labels index the project's classes (``Car, Pedestrian, Cyclist``),
    the GT labels are mapped to them by name (:meth:`Sequence.gt_labels`)."""
    hits = defaultdict(lambda: defaultdict(list))      # track -> gt id -> [iou]
    gt_rows = defaultdict(dict)                        # gt id -> frame -> (box, points)
    at_frame = defaultdict(list)                       # frame -> [(track, row)]
    for t in trackset:
        for row, f in enumerate(t.frame_idx):
            at_frame[int(f)].append((t, row))
    for f, items in at_frame.items():
        gt = sequence.frames[f].gt
        if gt is None or not len(gt):
            continue
        world = ego_to_world_boxes(gt.bboxes_3d, sequence.frames[f].ego2world)
        gt_labels = sequence.gt_labels(f)
        for g, gid in enumerate(gt.track_ids):
            gt_rows[(int(gt_labels[g]), str(gid))][f] = (world[g], int(gt.num_lidar_pts[g]))
        pred = np.stack([t.boxes_world[row] for t, row in items])
        iou = iou_3d(pred, world)
        same = np.array([t.label for t, _ in items])[:, None] == gt_labels[None, :]
        iou = np.where(same, iou, 0.0)
        for i, (t, _) in enumerate(items):
            for g in np.flatnonzero(iou[i] >= min_iou):
                hits[t.track_id][(int(gt_labels[g]), str(gt.track_ids[g]))].append(
                    float(iou[i, g]))
    out = {}
    for t in trackset:
        cand = hits.get(t.track_id)
        if not cand:
            continue
        key = max(cand, key=lambda k: (len(cand[k]), float(np.mean(cand[k]))))
        rows = {int(f): r for r, f in enumerate(t.frame_idx)}
        frames = sorted(set(gt_rows[key]) & set(rows))
        best = max(frames, key=lambda f: (gt_rows[key][f][1], -f))
        box, pts = gt_rows[key][best]
        out[t.track_id] = BaseBox(rows[best], np.array(box, np.float64), key[1], pts)
    return out
