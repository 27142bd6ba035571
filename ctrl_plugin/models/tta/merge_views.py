"""Merge of Track TTA's views (paper §3.4 "Track TTA"): pure numpy.

Shape shorthand: V = views, F = proposals (time steps) of one track. The V predictions of one
track, each already mapped back to the track's reference pose (ego frame of its first frame;
:func:`ctrl_plugin.geometry.tta_views.invert_view_boxes`), LiDAR boxes ``(x, y, z_bottom, l,
w, h, yaw)``, are merged time step by time step: the score-weighted mean of the centres ``(x,
y, z_centre)`` and sizes, the **circular median** of the headings (robust to one view's
heading flip), the plain mean of the scores.
"""
from typing import NamedTuple

import numpy as np

from ...geometry.tta_views import circular_median


class MergedBoxes(NamedTuple):
    """The merge of V views of one track."""

    boxes: np.ndarray   #: ``(F, 7)`` float64 LiDAR boxes, reference pose, bottom z
    scores: np.ndarray  #: ``(F,)`` float64 mean score over the views


def merge_views(boxes: np.ndarray, scores: np.ndarray) -> MergedBoxes:
    """Merge ``(V, F, 7)`` boxes (already mapped back, see :func:`invert_view_boxes`) with
    ``(V, F)`` scores, per time step (see module doc). Weights are the scores; a time step
    whose scores are all 0 falls back to equal weights.

    Raises:
        ValueError: on shape mismatch, no view, or non-finite values.
    """
    boxes = np.asarray(boxes, np.float64)
    scores = np.asarray(scores, np.float64)
    if boxes.ndim != 3 or boxes.shape[2] != 7 or scores.shape != boxes.shape[:2]:
        raise ValueError(f'merge_views: expected boxes (V, F, 7) and scores (V, F), got '
                         f'{boxes.shape} and {scores.shape}')
    if boxes.shape[0] == 0:
        raise ValueError('merge_views: no view to merge')
    if not (np.isfinite(boxes).all() and np.isfinite(scores).all()):
        raise ValueError('merge_views: boxes or scores contain NaN or inf')
    w = np.clip(scores, 0.0, None)
    total = w.sum(0)
    w = np.where(total > 0, w / np.where(total > 0, total, 1.0), 1.0 / boxes.shape[0])
    centre = boxes[..., :3].copy()
    centre[..., 2] += boxes[..., 5] / 2
    centre = (w[..., None] * centre).sum(0)
    size = (w[..., None] * boxes[..., 3:6]).sum(0)
    yaw = circular_median(boxes[..., 6], axis=0)
    out = np.c_[centre[:, :2], centre[:, 2] - size[:, 2] / 2, size, yaw]
    return MergedBoxes(out, scores.mean(0))
