"""Tracker speed (always) and quality on the synthetic bench val split (``--quality``).

    python benchmarks/bench_tracker.py                 # speed table, target below
    python benchmarks/bench_tracker.py --quality       # + MOTA / IDS / T-FN table

**Speed**: a 200-frame sequence of objects moving at constant velocity in 3 classes, detected
with 90 % probability with box noise, plus false positives, ``D`` detections per frame (50, 100,
200, 400). Target: ``D = 200`` tracked in < 1 s on one core (the paper: 4 s per sequence on a
GPU for its tracker).

**Quality** (needs ``data/synthetic/bench/val`` and its simulated detections, made by
``tools/synth.py`` and ``tools/simulate_detections.py``; paths below): MOTA / IDS at LEVEL_2
and L2 3D APH for forward-only, forward + fill, forward + fill + forward extension and
bidirectional tracking (default settings = the paper's, and ``OFFLINE_SETTINGS``: the
issue-15 distance round, velocity initialisation, interpolated gaps, extension of tracks seen
at least twice), and T-FN of the detections vs the tracker outputs (paper: vehicle
T-FN 2.05 % → 0.48 %). Prints tables; exits 1 when the speed target is missed.
"""
import argparse
import math
import os
import sys
import time

import numpy as np
import torch

from ctrl_plugin.structures import FrameDetections
from ctrl_plugin.tracking import BidirectionalImmortalTracker, track_sequence
from ctrl_plugin.tracking.bidirectional_immortal_tracker import OFFLINE_SETTINGS

TARGET_S = 1.0
FRAMES = 200


def synthetic_detections(per_frame: int, seed: int = 0):
    """Detections of a moving scene with about ``per_frame`` boxes per frame."""
    rng = np.random.default_rng(seed)
    n_obj = int(per_frame / 0.95)
    labels = rng.choice(3, n_obj, p=[0.6, 0.3, 0.1])
    sizes = np.array([[4.5, 1.9, 1.6], [0.8, 0.8, 1.75], [1.8, 0.7, 1.7]])[labels]
    pos = rng.uniform(-100, 100, (n_obj, 2))
    heading = rng.uniform(-math.pi, math.pi, n_obj)
    speed = np.array([10.0, 1.4, 5.0])[labels] * rng.uniform(0, 1, n_obj)
    vel = np.c_[np.cos(heading), np.sin(heading)] * speed[:, None]
    frames = []
    for f in range(FRAMES):
        p = pos + vel * 0.1 * f
        seen = rng.random(n_obj) < 0.9
        boxes = np.c_[p[seen] + rng.normal(0, 0.1, (seen.sum(), 2)), np.zeros(seen.sum()),
                      sizes[seen], heading[seen] + rng.normal(0, 0.03, seen.sum())]
        n_fp = max(0, per_frame - len(boxes))
        fp = np.c_[rng.uniform(-100, 100, (n_fp, 2)), np.zeros(n_fp), sizes[:n_fp],
                   rng.uniform(-math.pi, math.pi, n_fp)]
        frames.append(FrameDetections(np.concatenate([boxes, fp]),
                                      rng.uniform(0.1, 1.0, len(boxes) + n_fp),
                                      np.concatenate([labels[seen], labels[:n_fp]])))
    return frames


def speed_table() -> bool:
    """Print the speed table; return True when the target holds."""
    print(f'{"detections/frame":>17}{"seconds":>9}{"frames/s":>10}{"tracks":>8}')
    ok = True
    for per_frame in (50, 100, 200, 400):
        frames = synthetic_detections(per_frame)
        stamps = np.arange(FRAMES) * 0.1
        poses = np.repeat(np.eye(4)[None], FRAMES, axis=0)
        start = time.perf_counter()
        ts = track_sequence(frames, stamps, poses)
        sec = time.perf_counter() - start
        print(f'{per_frame:>17d}{sec:>9.2f}{FRAMES / sec:>10.0f}{len(ts):>8d}')
        if per_frame == 200:
            ok = sec < TARGET_S
    print(f'target: 200 detections/frame in < {TARGET_S:.0f} s -> {"yes" if ok else "NO"}')
    return ok


VARIANTS = {
    'forward only': dict(fill_gaps=False, extend_forward=False, backtrace=False),
    'forward + fill': dict(fill_gaps=True, extend_forward=False, backtrace=False),
    'forward + fill + ext': dict(fill_gaps=True, extend_forward=True, backtrace=False),
    'bidirectional': dict(fill_gaps=True, extend_forward=True, backtrace=True),
    'bidir, offline': dict(OFFLINE_SETTINGS),
}


def quality_table(gt_root: str, det_root: str) -> None:
    """MOTA / IDS / APH / T-FN of the tracker variants on the bench val split."""
    from ctrl_plugin.data import read_sequences
    from ctrl_plugin.evaluation.functional import (
        detections_eval_set,
        evaluate_all,
        gt_eval_set,
        trackset_eval_set,
    )
    from ctrl_plugin.structures import SequenceDetections
    seqs = read_sequences(gt_root)
    dets = [SequenceDetections.load(os.path.join(det_root, f'{s.name}.npz')) for s in seqs]
    gt = gt_eval_set(seqs)
    classes = ('Car', 'Pedestrian', 'Cyclist')
    head = f'{"":<22}' + ''.join(f'{c[:3] + " " + m:>11}' for c in classes
                                 for m in ('MOTA', 'IDS', 'APH', 'T-FN%'))
    print(head)
    rep = evaluate_all(gt, detections_eval_set(seqs, dets), with_mot=False)
    row = f'{"detections":<22}'
    for c in classes:
        row += f'{"-":>11}{"-":>11}{100 * rep.det_3d.aph[(c, 2)]:>11.2f}' \
               f'{rep.inspection[c].t_fn_pct:>11.2f}'
    print(row)
    for name, kw in VARIANTS.items():
        tracker = BidirectionalImmortalTracker(**kw)
        tss = [track_sequence(d, s.timestamps, s.poses, tracker) for s, d in zip(seqs, dets)]
        rep = evaluate_all(gt, trackset_eval_set(seqs, tss), with_mot=True)
        row = f'{name:<22}'
        for c in classes:
            m = rep.mot[c]
            row += f'{100 * m.mota:>11.2f}{m.mismatches:>11d}' \
                   f'{100 * rep.det_3d.aph[(c, 2)]:>11.2f}{rep.inspection[c].t_fn_pct:>11.2f}'
        print(row)


def main(argv=None) -> int:
    """Run the benchmark."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--quality', action='store_true')
    parser.add_argument('--gt', default='data/synthetic/bench/val')
    parser.add_argument('--dets', default='work_dirs/main/waymo_offline_v2_tracks/dets/val')
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    ok = speed_table()
    if args.quality:
        quality_table(args.gt, args.dets)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
