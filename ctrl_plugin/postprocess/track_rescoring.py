"""Points-free rescoring baseline: a classifier on track-level features gives every box of a
track the track's new score (no points, no boxes changed).

It answers "why train a network on points?" for the scores: whatever the refiner's score
gains over this baseline comes from the points (or from its box refinement), not from
knowing how a track was observed.

Features of a track (:func:`track_features`, ``D = len(FEATURES)``), world frame:
observed count, observed fraction, length (boxes), log length, mean / max / min / std of the
scores of the observed boxes (all boxes when none is observed), mean score of all boxes,
median ``l, w, h`` of the observed boxes and the std of each, median speed between
consecutive observed boxes (m/frame), the largest observed-box gap (frames).

Label of a training track (:func:`track_labels`): 1 when at least half of its observed boxes
have 3D IoU ≥ ``iou`` (default 0.3: "is a real object") with a GT box of its class in
their frame, else 0. One scikit-learn ``HistGradientBoostingClassifier`` per class (a
class with only one label value in training keeps a constant score = that label's rate).

New score of a box: ``p(track) · score`` (``combine='product'``, the default) or
``p(track)`` (``combine='track'``). The default was chosen on bench val (detector v2):
``'track'`` also gives the extrapolated boxes of a track its full score, and vehicle L2 APH
falls to 39.7 % (tracks: 76.0 %), while ``'product'`` gives 78.8 %.
"""
import math
from dataclasses import dataclass, field
from typing import Dict, List
from typing import Sequence as Seq

import numpy as np

from ..geometry import ego_to_world_boxes, iou_3d
from ..structures import Sequence, Track, TrackSet, TrackSource

FEATURES = ('observed', 'observed_frac', 'length', 'log_length', 'score_mean', 'score_max',
            'score_min', 'score_std', 'score_all_mean', 'l', 'w', 'h', 'l_std', 'w_std',
            'h_std', 'speed', 'max_gap')
COMBINE = ('track', 'product')


def track_features(track: Track) -> np.ndarray:
    """``(D,)`` float64 features of one track (see module doc)."""
    obs = track.source == TrackSource.OBSERVED
    ref = obs if obs.any() else np.ones(len(track), bool)
    s = track.scores[ref]
    b = track.boxes_world[ref]
    frames = track.frame_idx[ref]
    if len(b) > 1:
        step = np.hypot(*np.diff(b[:, :2], axis=0).T) / np.maximum(np.diff(frames), 1)
        speed, gap = float(np.median(step)), float(np.diff(frames).max())
    else:
        speed, gap = 0.0, 0.0
    n = len(track)
    return np.array([obs.sum(), obs.mean(), n, math.log1p(n), s.mean(), s.max(), s.min(),
                     s.std(), track.scores.mean(), *np.median(b[:, 3:6], axis=0),
                     *b[:, 3:6].std(axis=0), speed, gap], np.float64)


def observed_gt_iou(trackset: TrackSet, sequence: Sequence,
                    same_class: bool = True) -> List[np.ndarray]:
    """Per track, ``(O,)`` the largest 3D IoU of each of its observed boxes with the GT boxes
    of that box's frame (of the track's class with ``same_class``; 0 where the frame has
    none; GT labels mapped to the project's classes by name). World frame; one IoU call per
    frame for all tracks together."""
    obs = [np.flatnonzero(t.source == TrackSource.OBSERVED) for t in trackset]
    frames = np.concatenate([t.frame_idx[o] for t, o in zip(trackset, obs)] + [np.zeros(0)])
    boxes = np.concatenate([t.boxes_world[o] for t, o in zip(trackset, obs)]
                           + [np.zeros((0, 7))])
    labels = np.concatenate([np.full(len(o), t.label) for t, o in zip(trackset, obs)]
                            + [np.zeros(0)])
    best = np.zeros(len(frames))
    order = np.argsort(frames, kind='stable')
    uniq, starts = np.unique(frames[order], return_index=True)
    for f, rows in zip(uniq.astype(int), np.split(order, starts[1:])):
        gt = sequence.frames[f].gt
        if gt is None or len(gt) == 0:
            continue
        iou = np.asarray(iou_3d(boxes[rows], ego_to_world_boxes(gt.bboxes_3d,
                                                                sequence.frames[f].ego2world)))
        if same_class:
            iou = np.where(labels[rows][:, None] == sequence.gt_labels(f)[None, :], iou, 0.0)
        best[rows] = iou.max(axis=1)
    return np.split(best, np.cumsum([len(o) for o in obs])[:-1]) if obs else []


def track_labels(trackset: TrackSet, sequence: Sequence, iou: float = 0.3) -> np.ndarray:
    """``(T,)`` int64 training labels of the tracks of one sequence (see module doc)."""
    return np.array([int(len(b) > 0 and (b >= iou).sum() >= 0.5 * len(b))
                     for b in observed_gt_iou(trackset, sequence)], np.int64)


@dataclass
class TrackRescorer:
    """Per-class classifiers of track-level features (see module doc).

    Args:
        combine: ``'track'`` (box score = p(track)) or ``'product'`` (p(track) · score).
        max_iter: boosting iterations of each classifier.
        seed: random state of the classifiers.
    """

    combine: str = 'product'
    max_iter: int = 200
    seed: int = 0
    models: Dict[int, object] = field(default_factory=dict)
    constant: Dict[int, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.combine not in COMBINE:
            raise ValueError(f'TrackRescorer: combine must be one of {COMBINE}, got '
                             f'{self.combine!r}')

    def fit(self, tracksets: Seq[TrackSet], labels: Seq[np.ndarray]) -> 'TrackRescorer':
        """Train on tracks with their :func:`track_labels` (same order)."""
        from sklearn.ensemble import HistGradientBoostingClassifier
        if len(tracksets) != len(labels):
            raise ValueError(f'TrackRescorer.fit: {len(tracksets)} tracksets, '
                             f'{len(labels)} label arrays')
        feats, cls, y = [], [], []
        for ts, lab in zip(tracksets, labels):
            if len(lab) != len(ts):
                raise ValueError(f'TrackRescorer.fit: {ts.sequence_name}: {len(ts)} tracks, '
                                 f'{len(lab)} labels')
            for t, v in zip(ts, lab):
                feats.append(track_features(t))
                cls.append(t.label)
                y.append(v)
        if not feats:
            raise ValueError('TrackRescorer.fit: no tracks to train on')
        feats, cls, y = np.stack(feats), np.asarray(cls), np.asarray(y)
        for c in np.unique(cls):
            sel = cls == c
            if len(np.unique(y[sel])) < 2:
                self.constant[int(c)] = float(y[sel].mean())
                continue
            model = HistGradientBoostingClassifier(max_iter=self.max_iter,
                                                   random_state=self.seed)
            self.models[int(c)] = model.fit(feats[sel], y[sel])
        return self

    def track_scores(self, trackset: TrackSet) -> np.ndarray:
        """``(T,)`` p(track is a real object) of every track."""
        out = np.zeros(len(trackset))
        if not len(trackset):
            return out
        feats = np.stack([track_features(t) for t in trackset])
        cls = np.array([t.label for t in trackset])
        for c in np.unique(cls):
            sel = cls == c
            if int(c) in self.models:
                out[sel] = self.models[int(c)].predict_proba(feats[sel])[:, 1]
            else:  # a class never seen in training: keep the observed-score mean
                out[sel] = self.constant.get(int(c), np.nan)
                if np.isnan(out[sel]).any():
                    out[sel] = feats[sel, FEATURES.index('score_mean')]
        return out

    def rescore(self, trackset: TrackSet) -> TrackSet:
        """A copy of ``trackset`` with the new scores (boxes, frames, sources unchanged)."""
        p = self.track_scores(trackset)
        tracks: List[Track] = []
        for t, pt in zip(trackset, p):
            scores = np.full(len(t), pt) if self.combine == 'track' else pt * t.scores
            tracks.append(Track(t.track_id, t.label, t.frame_idx, t.boxes_world,
                                np.clip(scores, 0.0, 1.0), t.source))
        return TrackSet(trackset.sequence_name, tracks, trackset.num_frames,
                        dict(trackset.metainfo, rescoring=self.combine))


@dataclass
class CrossFit:
    """Result of :func:`crossfit_rescore`: the rescored TrackSets (input order) and the model
    fitted on all of them."""

    rescored: List[TrackSet]
    model: TrackRescorer


def crossfit_rescore(tracksets: Seq[TrackSet], labels: Seq[np.ndarray], *, folds: int = 2,
                     combine: str = 'product') -> CrossFit:
    """Rescore training tracks without scoring a track with a model that saw it: sequence
    ``k`` goes to fold ``k mod folds`` and is rescored by a model fitted on the other folds
    (proposals whose scores look like those of unseen data, for training the refiner); the
    returned model is fitted on every sequence (for unseen data). ``labels`` as
    :func:`track_labels`, same order; ``2 <= folds <= len(tracksets)``."""
    if not 2 <= folds <= len(tracksets):
        raise ValueError(f'crossfit_rescore: folds must be in [2, {len(tracksets)}] (the '
                         f'number of sequences), got {folds}')
    rescored: List[TrackSet] = [None] * len(tracksets)
    for fold in range(folds):
        rest = [k for k in range(len(tracksets)) if k % folds != fold]
        model = TrackRescorer(combine=combine).fit([tracksets[k] for k in rest],
                                                   [labels[k] for k in rest])
        for k in range(fold, len(tracksets), folds):
            rescored[k] = model.rescore(tracksets[k])
    return CrossFit(rescored, TrackRescorer(combine=combine).fit(tracksets, labels))
