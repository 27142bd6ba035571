"""Which way objects point, and which way a detector says they point: per class, the share of
GT boxes that have the ego on their left (what right-hand traffic gives an object driving
beside the ego's road), and, with ``--detections``, the heading errors of the detections
nearest each GT box.

    python tools/analysis_tools/heading_cues.py --seq-root data/synthetic/bench/train
    python tools/analysis_tools/heading_cues.py --seq-root data/synthetic/bench/val \
        --frame-interval 4 --detections work_dirs/main/fsd/val/detections

Boxes are mmdet3d LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)`` in each frame's **ego** frame
(GT from the sequences, detections from ``<sequence>.npz`` files with ``frame_idx``,
``bbox_3d``, ``score``, ``label``, as the auto-labeller writes them, or TrackSets of any later
stage, world-frame boxes brought into each frame's ego frame). GT boxes count with at
least ``--min-points`` LiDAR points. A GT box's detection: the nearest of its class in BEV
centre distance, within ``--max-dist`` m, score ≥ ``--score-thr``. Heading error: ``|Δyaw|``
wrapped into [0, π]; *weight*: ``1 − |Δyaw| / π`` (the evaluator's ``heading_weight``), the
factor APH gives a true positive (a heading at random averages 0.5). These are our
inspection numbers, not a metric of the evaluator. A mirror flip of the training data
(``RandomFlip3D`` about one axis) turns "ego on the left" into "ego on the right"; a rotation
keeps it. *axis10°*: the share of GT headings within 10° of an axis of the ego frame (how
aligned the world's traffic is with the ego, which a voxel grid finds easier). With
``--moving-speed V`` each class is split into GT boxes that move at ≥ V m/s and the rest
(*standing*): a GT box's speed is its track's BEV travel in the **world** frame over a
centred 1 s window (:func:`ctrl_plugin.postprocess.window_travel`, as ``HeadingFromMotion``
measures it); a track seen for under 0.5 s has no speed and counts as standing.

    python tools/analysis_tools/heading_cues.py --seq-root data/synthetic/bench/val \
        --detections work_dirs/main/fsd/val/final --moving-speed 0.5
"""
import argparse
import os
import sys
from typing import Dict, List, NamedTuple, Optional, Sequence

import numpy as np

from ctrl_plugin.evaluation.functional.detection import heading_weight
from ctrl_plugin.geometry import transform_points, world_to_ego_boxes, wrap_yaw
from ctrl_plugin.postprocess import window_travel
from ctrl_plugin.sequences import list_sequences, read_sequence
from ctrl_plugin.structures import TrackSet


def ego_on_left(boxes: np.ndarray) -> np.ndarray:
    """``(N, 7)`` ego-frame boxes → ``(N,)`` bool: the ego (origin) lies to the left of the
    box's heading (z-component of heading × (origin − centre) > 0)."""
    x, y, yaw = boxes[:, 0], boxes[:, 1], boxes[:, 6]
    return np.sin(yaw) * x - np.cos(yaw) * y > 0


def heading_error(pred_yaw: np.ndarray, gt_yaw: np.ndarray) -> np.ndarray:
    """``|Δyaw|`` wrapped into [0, π] (radians), elementwise."""
    return np.abs(wrap_yaw(pred_yaw - gt_yaw))


def nearest_matches(det_boxes: np.ndarray, gt_boxes: np.ndarray, max_dist: float
                    ) -> np.ndarray:
    """Per GT box the index of the nearest detection in BEV centre distance (≤ ``max_dist``
    m), −1 where none: ``(G,)`` int64. Detections may serve several GT boxes."""
    if not len(det_boxes) or not len(gt_boxes):
        return np.full(len(gt_boxes), -1, dtype=np.int64)
    d = np.hypot(gt_boxes[:, None, 0] - det_boxes[None, :, 0],
                 gt_boxes[:, None, 1] - det_boxes[None, :, 1])
    j = d.argmin(1)
    return np.where(d[np.arange(len(gt_boxes)), j] <= max_dist, j, -1).astype(np.int64)


def near_axis(yaw: np.ndarray, tol: float = np.pi / 18) -> np.ndarray:
    """``(N,)`` bool: ``yaw`` (radians, ego frame) lies within ``tol`` (default 10°) of one
    of the ego's axes ±x, ±y (uniform headings: ``4 · 2 · tol / 2π``, 22.2 % at 10°)."""
    return np.abs(wrap_yaw(np.asarray(yaw, np.float64), period=np.pi / 2)) < tol


def gt_speeds(frames: Sequence, window: float = 1.0) -> List[Optional[np.ndarray]]:
    """Per frame of ``frames`` (time-ordered, each with ``timestamp`` s, ``ego2world``
    ``(4, 4)`` and ``gt`` or None) the ``(N,)`` float64 BEV speed (m/s) of each GT box: the
    world-frame travel of its track (same ``track_ids``) over a centred ``window`` s; NaN
    where that window spans under ``window / 2`` (tracks seen that briefly). None for a
    frame without GT."""
    obs: Dict[str, list] = {}
    out: List[Optional[np.ndarray]] = []
    for i, f in enumerate(frames):
        if f.gt is None:
            out.append(None)
            continue
        centres = transform_points(f.gt.bboxes_3d[:, :3], f.ego2world)     # world frame
        out.append(np.full(len(centres), np.nan))
        for k, tid in enumerate(f.gt.track_ids):
            obs.setdefault(str(tid), []).append((f.timestamp, centres[k, 0], centres[k, 1],
                                                 i, k))
    for rows in obs.values():
        a = np.array(rows, dtype=np.float64)
        tr = window_travel(a[:, 0], a[:, 1:3], window)
        speed = np.where(tr.span >= window / 2 - 1e-9, tr.speed, np.nan)
        for v, i, k in zip(speed, a[:, 3].astype(int), a[:, 4].astype(int)):
            out[i][k] = v
    return out


def load_detections(path: str, seq) -> Dict[str, np.ndarray]:
    """``<sequence>.npz`` of per-frame detections (``frame_idx``, ``label``, ``score``,
    ``bbox_3d`` in the ego frame) or a TrackSet (``boxes_world``: tracks, refined or final
    labels), as flat arrays with the boxes in each frame's ego frame (``seq`` gives the
    poses). Each array is read once (an NpzFile re-reads a key on every access)."""
    with np.load(path) as f:
        if 'boxes_world' not in f.files:
            return {k: f[k] for k in ('frame_idx', 'label', 'score', 'bbox_3d')}
    ts = TrackSet.load(path)
    parts = [(i, t.labels, t.scores, world_to_ego_boxes(t.boxes_world, seq.frames[i].ego2world))
             for i, t in sorted(ts.by_frame().items()) if i < len(seq.frames)]
    if not parts:
        return dict(frame_idx=np.zeros(0, np.int64), label=np.zeros(0, np.int64),
                    score=np.zeros(0), bbox_3d=np.zeros((0, 7)))
    return dict(frame_idx=np.concatenate([np.full(len(p[1]), p[0]) for p in parts]),
                label=np.concatenate([p[1] for p in parts]),
                score=np.concatenate([p[2] for p in parts]),
                bbox_3d=np.concatenate([p[3] for p in parts]))


def _pct(mask: np.ndarray) -> float:
    """Share of True in ``mask``, %; NaN when empty."""
    return 100.0 * float(mask.mean()) if len(mask) else float('nan')


def _forward(yaw: np.ndarray) -> np.ndarray:
    """Whether ``yaw`` points within 45° of +x."""
    return heading_error(yaw, np.zeros_like(yaw)) < np.pi / 4


class HeadingRow(NamedTuple):
    """One class: GT boxes counted, % with the ego on their left, % heading within 10° of an
    ego axis (``near_axis``), and over the matched GT
    boxes: count, % within 22.5° / about 90° (67.5–112.5°) / about π (> 157.5°), the mean
    APH weight, and the % of GT and of matched detections pointing within 45° of the ego's
    forward axis (+x)."""

    name: str
    gt: int
    ego_left_pct: float
    axis_pct: float
    matched: int
    right_pct: float
    side_pct: float
    turned_pct: float
    weight: float
    gt_forward_pct: float
    det_forward_pct: float


def heading_rows(gt: Dict[int, List[np.ndarray]], pairs: Dict[int, List[np.ndarray]],
                 classes) -> List[HeadingRow]:
    """Rows from per-row lists of ``(N, 7)`` GT boxes and of ``(M, 2)`` matched
    ``(gt_yaw, det_yaw)`` pairs, keyed by the index of the row's name in ``classes``."""
    rows = []
    for c, name in enumerate(classes):
        g = np.concatenate(gt.get(c, [np.zeros((0, 7))]))
        p = np.concatenate(pairs.get(c, [np.zeros((0, 2))]))
        e = heading_error(p[:, 1], p[:, 0])
        rows.append(HeadingRow(name, len(g), _pct(ego_on_left(g)),
                               _pct(near_axis(g[:, 6])), len(p),
                               _pct(e < np.pi / 8), _pct(np.abs(e - np.pi / 2) < np.pi / 8),
                               _pct(e > 7 * np.pi / 8),
                               float(heading_weight(p[:, 1], p[:, 0]).mean()) if len(p)
                               else float('nan'),
                               _pct(_forward(p[:, 0])), _pct(_forward(p[:, 1]))))
    return rows


def main(argv=None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seq-root', required=True, help='directory of sequences (GT)')
    parser.add_argument('--frame-interval', type=int, default=1, help='every n-th frame')
    parser.add_argument('--detections', help='directory of <sequence>.npz detections or '
                                                 'TrackSets (tracks, refined, final labels)')
    parser.add_argument('--min-points', type=int, default=5)
    parser.add_argument('--max-dist', type=float, default=0.5, help='metres')
    parser.add_argument('--score-thr', type=float, default=0.3)
    parser.add_argument('--moving-speed', type=float,
                        help='m/s: split each class into GT boxes moving at least this fast '
                             '(world frame, 1 s window) and the rest')
    args = parser.parse_args(argv)
    if args.frame_interval < 1:
        print('error: --frame-interval must be >= 1', file=sys.stderr)
        return 2
    split = args.moving_speed is not None
    if split and not (np.isfinite(args.moving_speed) and args.moving_speed >= 0):
        print('error: --moving-speed must be a finite speed >= 0 m/s', file=sys.stderr)
        return 2
    names = list_sequences(args.seq_root)
    if args.detections:
        missing = [n for n in names
                   if not os.path.isfile(os.path.join(args.detections, n + '.npz'))]
        if missing:
            print(f'error: {args.detections}: no detections for {", ".join(missing)}',
                  file=sys.stderr)
            return 2
    gt, pairs, classes = {}, {}, None
    for n in names:
        seq = read_sequence(os.path.join(args.seq_root, n))
        classes = classes or seq.metainfo['classes']
        det = None
        if args.detections:
            det = load_detections(os.path.join(args.detections, n + '.npz'), seq)
        speeds = gt_speeds(seq.frames) if split else None
        for pos in range(0, len(seq.frames), args.frame_interval):
            frame = seq.frames[pos]
            inst = frame.gt
            if inst is None:
                continue
            keep = inst.num_lidar_pts >= args.min_points
            boxes, labels = inst.bboxes_3d[keep], inst.labels[keep]
            keys = labels                 # a row per class, or per class moving / standing
            if split:
                keys = 2 * labels + (~(speeds[pos][keep] >= args.moving_speed)).astype(np.int64)
            for key in np.unique(keys):
                c = key // 2 if split else key
                g = boxes[keys == key]
                gt.setdefault(int(key), []).append(g)
                if det is None:
                    continue
                m = ((det['frame_idx'] == frame.frame_idx) & (det['label'] == c)
                     & (det['score'] >= args.score_thr))
                d = det['bbox_3d'][m]
                j = nearest_matches(d, g, args.max_dist)
                hit = j >= 0
                pairs.setdefault(int(key), []).append(np.stack([g[hit, 6], d[j[hit], 6]], 1))
    if classes is None:
        print(f'error: {args.seq_root}: no sequences', file=sys.stderr)
        return 2
    rows = ([f'{n} {w}' for n in classes for w in ('moving', 'standing')] if split
            else list(classes))
    width = max(12, max(len(r) for r in rows) + 1)
    where = (f'; detections {args.detections} (score ≥ {args.score_thr}, ≤ {args.max_dist} m)'
             if args.detections else '')
    moving = f'; moving: ≥ {args.moving_speed} m/s' if split else ''
    print(f'{args.seq_root}, every {args.frame_interval}. frame, GT boxes with ≥ '
          f'{args.min_points} points{where}{moving}')
    matched = ('matched', '<22.5°%', '~90°%', '~180°%', 'weight', 'GT fwd%', 'det fwd%')
    head = ('class', 'GT', 'ego left%', 'axis10°%') + (matched if args.detections else ())
    print(''.join(f'{h:>10}' if i else f'{h:<{width}}' for i, h in enumerate(head)))
    for r in heading_rows(gt, pairs, rows):
        vals = [f'{r.gt:>10d}', f'{r.ego_left_pct:>10.1f}', f'{r.axis_pct:>10.1f}']
        if args.detections:
            vals += [f'{r.matched:>10d}', f'{r.right_pct:>10.1f}', f'{r.side_pct:>10.1f}',
                     f'{r.turned_pct:>10.1f}', f'{r.weight:>10.3f}', f'{r.gt_forward_pct:>10.1f}',
                     f'{r.det_forward_pct:>10.1f}']
        print(f'{r.name:<{width}}' + ''.join(vals))
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
