"""Speed of the full evaluation (AP/APH 3D + strict + BEV, inspection, optionally MOT).

    python benchmarks/bench_eval.py [--frames 200] [--boxes 150] [--mot]

A synthetic scene of ``frames`` frames with ``boxes`` GT boxes each (mixed classes, spread over
±75 m) and as many predictions (GT + noise, some misses and false positives, random scores).
Targets (one CPU thread): the detection + inspection evaluation of 200 frames × 150 boxes in
< 2 s; with ``--mot``, the official-rule MOT metrics over the 101 official score cutoffs in
< 2 s more (the py-motmetrics-rule walk, one cutoff at a time, is timed beside it for
reference). Prints a table and exits 1 if a target is missed.
"""
import argparse
import math
import sys
import time

import numpy as np
import torch

from ctrl_plugin.evaluation.functional import EvalSet, evaluate_all, evaluate_mot
from ctrl_plugin.evaluation.functional.detection import class_pairs

TARGET_S = 2.0


def make_sets(frames: int, boxes: int, seed: int = 0):
    """GT and predictions as EvalSets (see module doc)."""
    rng = np.random.default_rng(seed)
    n = frames * boxes
    fid = np.repeat(np.arange(frames), boxes)
    labels = rng.choice(3, n, p=[0.6, 0.3, 0.1])
    sizes = np.array([[4.5, 1.9, 1.6], [0.8, 0.8, 1.75], [1.8, 0.7, 1.7]])[labels]
    gt_boxes = np.c_[rng.uniform(-75, 75, (n, 2)), np.zeros(n), sizes,
                     rng.uniform(-math.pi, math.pi, n)]
    keys = {f: ('bench', f) for f in range(frames)}
    gt = EvalSet(fid, gt_boxes, labels, np.ones(n), np.tile(np.arange(boxes), frames),
                 rng.integers(1, 300, n), np.where(rng.random(n) < 0.2, 2, 1),
                 np.zeros(n, np.int64), keys)
    keep = rng.random(n) < 0.9
    pred_boxes = gt_boxes[keep] + np.c_[rng.normal(0, 0.1, (keep.sum(), 3)),
                                        np.zeros((keep.sum(), 3)),
                                        rng.normal(0, 0.05, keep.sum())]
    n_fp = int(0.1 * n)
    fp_boxes = np.c_[rng.uniform(-75, 75, (n_fp, 2)), np.zeros(n_fp), sizes[:n_fp],
                     rng.uniform(-math.pi, math.pi, n_fp)]
    pb = np.concatenate([pred_boxes, fp_boxes])
    pf = np.concatenate([fid[keep], rng.integers(0, frames, n_fp)])
    pl = np.concatenate([labels[keep], labels[:n_fp]])
    m = len(pb)
    pred = EvalSet(pf, pb, pl, rng.uniform(0, 1, m), np.concatenate(
        [np.tile(np.arange(boxes), frames)[keep], np.arange(n_fp) + 10_000]), np.full(m, -1),
        np.zeros(m, np.int64), np.zeros(m, np.int64), keys)
    return gt, pred


def main(argv=None) -> int:
    """Run and report; 0 when the target is met."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=200)
    parser.add_argument('--boxes', type=int, default=150)
    parser.add_argument('--mot', action='store_true', help='also time the MOT metrics')
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    gt, pred = make_sets(args.frames, args.boxes)
    start = time.perf_counter()
    report = evaluate_all(gt, pred, with_mot=False)
    t_det = time.perf_counter() - start
    print(f'{"case":<44}{"seconds":>9}{"target":>8}  ok')
    ok = t_det < TARGET_S
    print(f'{f"detection+inspection {args.frames}x{args.boxes}":<44}{t_det:>9.2f}'
          f'{TARGET_S:>8.1f}  {"yes" if ok else "NO"}')
    if args.mot:
        pairs = {label: class_pairs(gt, pred, label) for label in range(3)}
        start = time.perf_counter()
        mot = evaluate_mot(gt, pred, pairs=pairs)
        t_mot = time.perf_counter() - start
        ok_mot = t_mot < TARGET_S
        ok = ok and ok_mot
        print(f'{"MOT, official rules, 101 cutoffs":<44}{t_mot:>9.2f}{TARGET_S:>8.1f}  '
              f'{"yes" if ok_mot else "NO"}')
        start = time.perf_counter()
        evaluate_mot(gt, pred, pairs=pairs, rules='motmetrics',
                     cutoffs=np.round(np.linspace(0, 1, 21), 2))
        print(f'{"MOT, motmetrics rules, 21 cutoffs (reference)":<44}'
              f'{time.perf_counter() - start:>9.2f}{"-":>8}')
        print(f'(sanity: Car MOTA {100 * mot["Car"].mota:.1f})')
    print(f'(sanity: Car L2 3D AP {100 * report.det_3d.ap[("Car", 2)]:.1f})')
    return 0 if ok else 1


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
