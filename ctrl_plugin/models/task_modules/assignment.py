"""Track-centric label assignment (CTRL §4.3), pure functions.

Shape shorthand: F proposals of one predicted track (one per frame), G GT boxes (all GT tracks
of the sequence, stacked), K GT tracks. Boxes are LiDAR ``(·, 7)`` in one common frame.

* **Track IoU**: ``TIoU(Ta, Tb) = Σ_{i ∈ Sa ∩ Sb} IoU(Ba^i, Bb^i) / |Sa ∪ Sb|`` with ``S`` the
  frame sets (3D IoU by default, BEV as an option).
* **Round 1**: GT tracks with ``TIoU > threshold`` are the predicted track's candidates; none →
  every proposal is negative.
* **Round 2**: frame by frame, the proposal is assigned the box of the candidate with the
  highest TIoU **that has a box in that frame**; frames where no candidate has one are
  negative.
* Classification target ``q = min(1, max(0, 2 · IoU − 0.5))`` with the IoU of the proposal and
  its assigned box (0 for negatives); regression target = the assigned box.
"""
from typing import NamedTuple

import numpy as np

from ...geometry import bev_iou, iou_3d


class AssignResult(NamedTuple):
    """Per proposal (``(F,)`` arrays unless noted).

    Attributes:
        gt_index: index into the GT boxes, ``-1`` for negatives.
        gt_track: GT track index (into the unique GT tracks), ``-1`` for negatives.
        iou: IoU of the proposal with its assigned box (0 for negatives).
        cls_target: ``q = clip(2 · IoU − 0.5, 0, 1)``.
        reg_target: ``(F, 7)`` the assigned GT box (the proposal itself for negatives).
        track_iou: ``(K,)`` TIoU of the predicted track with every GT track.
    """

    gt_index: np.ndarray
    gt_track: np.ndarray
    iou: np.ndarray
    cls_target: np.ndarray
    reg_target: np.ndarray
    track_iou: np.ndarray


def soft_target(iou: np.ndarray) -> np.ndarray:
    """The paper's soft classification target ``min(1, max(0, 2 · IoU − 0.5))``."""
    return np.clip(2.0 * np.asarray(iou, np.float64) - 0.5, 0.0, 1.0)


def _pair_iou(a: np.ndarray, b: np.ndarray, mode: str) -> np.ndarray:
    return (iou_3d if mode == '3d' else bev_iou)(a, b, aligned=True).astype(np.float64)


def track_iou(frames_a: np.ndarray, boxes_a: np.ndarray, frames_b: np.ndarray,
              boxes_b: np.ndarray, mode: str = '3d') -> float:
    """TIoU of two tracks given as (frame indices, boxes); frames unique within a track."""
    frames_a, frames_b = np.asarray(frames_a), np.asarray(frames_b)
    union = len(np.union1d(frames_a, frames_b))
    if union == 0:
        return 0.0
    common, ia, ib = np.intersect1d(frames_a, frames_b, return_indices=True)
    if len(common) == 0:
        return 0.0
    return float(_pair_iou(np.asarray(boxes_a)[ia], np.asarray(boxes_b)[ib], mode).sum()
                 / union)


def assign_track(prop_frames: np.ndarray, proposals: np.ndarray, gt_frames: np.ndarray,
                 gt_boxes: np.ndarray, gt_tracks: np.ndarray, threshold: float,
                 mode: str = '3d') -> AssignResult:
    """Two-round track-centric assignment of one predicted track (see module doc).

    Args:
        prop_frames: ``(F,)`` frame of each proposal; proposals: ``(F, 7)``.
        gt_frames, gt_boxes, gt_tracks: ``(G,)``, ``(G, 7)``, ``(G,)`` GT boxes of the
            candidate class with their frame and track id (any hashable values).
        threshold: round-1 TIoU threshold.
        mode: ``'3d'`` or ``'bev'`` IoU.
    """
    f = len(prop_frames)
    proposals = np.asarray(proposals, np.float64).reshape(-1, 7)
    neg = AssignResult(np.full(f, -1), np.full(f, -1), np.zeros(f), np.zeros(f),
                       proposals.copy(), np.zeros(0))
    if len(gt_boxes) == 0 or f == 0:
        return neg
    uniq, track_of = np.unique(np.asarray(gt_tracks).astype(str), return_inverse=True)
    tious = np.array([track_iou(prop_frames, proposals, gt_frames[track_of == k],
                                gt_boxes[track_of == k], mode) for k in range(len(uniq))])
    cand = np.flatnonzero(tious > threshold)
    if len(cand) == 0:
        return neg._replace(track_iou=tious)
    cand = cand[np.argsort(-tious[cand], kind='stable')]  # best TIoU first
    gt_index = np.full(f, -1)
    for k in cand:
        rows = np.flatnonzero(track_of == k)
        frame_to_gt = dict(zip(np.asarray(gt_frames)[rows].tolist(), rows.tolist()))
        for i, fr in enumerate(np.asarray(prop_frames).tolist()):
            if gt_index[i] < 0 and fr in frame_to_gt:
                gt_index[i] = frame_to_gt[fr]
    pos = gt_index >= 0
    iou = np.zeros(f)
    if pos.any():
        iou[pos] = _pair_iou(proposals[pos], np.asarray(gt_boxes)[gt_index[pos]], mode)
    reg = proposals.copy()
    reg[pos] = np.asarray(gt_boxes, np.float64)[gt_index[pos]]
    gt_track = np.where(pos, track_of[np.maximum(gt_index, 0)], -1)
    return AssignResult(gt_index, gt_track, iou, soft_target(iou) * pos, reg, tious)


def assign_object_centric(prop_frames: np.ndarray, proposals: np.ndarray,
                          gt_frames: np.ndarray, gt_boxes: np.ndarray, gt_tracks: np.ndarray,
                          pos_iou: float, mode: str = '3d') -> AssignResult:
    """The paper's object-centric ablation: per frame, the GT box with the highest IoU,
    positive when ``IoU ≥ pos_iou`` (0.45 vehicle / 0.35 pedestrian in the paper)."""
    f = len(prop_frames)
    proposals = np.asarray(proposals, np.float64).reshape(-1, 7)
    gt_index = np.full(f, -1)
    iou = np.zeros(f)
    if len(gt_boxes):
        fn = iou_3d if mode == '3d' else bev_iou
        for i, fr in enumerate(np.asarray(prop_frames).tolist()):
            rows = np.flatnonzero(np.asarray(gt_frames) == fr)
            if len(rows):
                ious = fn(proposals[i:i + 1], np.asarray(gt_boxes)[rows])[0]
                j = int(np.argmax(ious))
                if ious[j] >= pos_iou:
                    gt_index[i], iou[i] = rows[j], float(ious[j])
    pos = gt_index >= 0
    reg = proposals.copy()
    reg[pos] = np.asarray(gt_boxes, np.float64)[gt_index[pos]]
    uniq, track_of = (np.unique(np.asarray(gt_tracks).astype(str), return_inverse=True)
                      if len(gt_boxes) else (np.zeros(0), np.zeros(0, np.int64)))
    gt_track = np.where(pos, track_of[np.maximum(gt_index, 0)] if len(gt_boxes) else -1, -1)
    return AssignResult(gt_index, gt_track, iou, soft_target(iou) * pos, reg,
                        np.zeros(len(uniq)))
