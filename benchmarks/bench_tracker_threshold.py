"""Choosing the tracker's detection score threshold for a noisy base detector.

    python benchmarks/bench_tracker_threshold.py --seq-root data/synthetic/bench/train \\
        --detections work_dirs/main/fsd/val/training/detections \\
        --sequences synth_00001 synth_00006 --thresholds 0 0.2 0.3 0.4 0.5 0.6 --chosen 0.3

Tracks the detections of each named sequence (``<detections>/<sequence>.npz``, the
auto-labeller's detector stage output; boxes ego frame ``(x, y, z_bottom, l, w, h, yaw)``)
with the default tracker (``BidirectionalImmortalTracker``, our settings) at every
``score_threshold`` (detections below it ignored) and scores the tracks against the GT of the
sequences: number of tracks and track boxes, L2 3D APH and T-FN per class (the project's
Waymo-rule evaluator; T-FN is the paper's inspection metric). Use train or val sequences, never
test: this is for choosing.

Targets at ``--chosen``: at most ``--max-track-fraction`` (default 0.15) of the tracks of the
lowest threshold (the refiner's training cost grows with the tracks), and no class's L2 APH
more than 0.5 points below the lowest threshold's. Exits 1 when a target is missed.
"""
import argparse
import os
import sys
import time

from ctrl_plugin.evaluation.functional import evaluate_all, gt_eval_set, trackset_eval_set
from ctrl_plugin.sequences import read_sequence
from ctrl_plugin.structures import SequenceDetections
from ctrl_plugin.tracking import BidirectionalImmortalTracker, track_sequence

CLASSES = ('Car', 'Pedestrian', 'Cyclist')


def parse_args(argv=None) -> argparse.Namespace:
    """The command line (module doc)."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--seq-root', required=True, help='directory of GT sequences')
    p.add_argument('--detections', required=True, help='directory of <sequence>.npz')
    p.add_argument('--sequences', nargs='+', required=True)
    p.add_argument('--thresholds', nargs='+', type=float, required=True)
    p.add_argument('--chosen', type=float, required=True, help='the threshold to check')
    p.add_argument('--max-track-fraction', type=float, default=0.15)
    return p.parse_args(argv)


def main(argv=None) -> int:
    """Print the table; 1 when a target at ``--chosen`` is missed."""
    args = parse_args(argv)
    if args.chosen not in args.thresholds:
        raise SystemExit(f'--chosen {args.chosen}: not one of --thresholds {args.thresholds}')
    seqs = [read_sequence(os.path.join(args.seq_root, n)) for n in args.sequences]
    dets = []
    for n in args.sequences:
        path = os.path.join(args.detections, n + '.npz')
        if not os.path.isfile(path):
            raise SystemExit(f'--detections: no file {path}')
        dets.append(SequenceDetections.load(path))
    gt = gt_eval_set(seqs)
    rows = {}
    print(f'{"threshold":>9} {"tracks":>7} {"boxes":>8} ' + ' '.join(
        f'{c[:3] + " APH":>8} {c[:3] + " T-FN":>9}' for c in CLASSES) + '   s')
    for thr in sorted(args.thresholds):
        start = time.perf_counter()
        sets = [track_sequence(d, s.timestamps, s.poses,
                               BidirectionalImmortalTracker(score_threshold=thr), s.name)
                for s, d in zip(seqs, dets)]
        rep = evaluate_all(gt, trackset_eval_set(seqs, sets), with_mot=False)
        aph = {c: 100 * rep.det_3d.aph[(c, 2)] for c in CLASSES}
        tfn = {c: rep.inspection[c].t_fn_pct for c in CLASSES}
        tracks = sum(len(ts) for ts in sets)
        boxes = sum(len(t) for ts in sets for t in ts)
        rows[thr] = (tracks, aph)
        print(f'{thr:>9.2f} {tracks:>7d} {boxes:>8d} ' + ' '.join(
            f'{aph[c]:>8.2f} {tfn[c]:>8.1f}%' for c in CLASSES)
            + f' {time.perf_counter() - start:4.0f}')
    low = min(rows)
    tracks, aph = rows[args.chosen]
    fails = []
    if tracks > args.max_track_fraction * rows[low][0]:
        fails.append(f'{tracks} tracks > {args.max_track_fraction} x {rows[low][0]}')
    fails += [f'{c} L2 APH {aph[c]:.2f} < {rows[low][1][c]:.2f} - 0.5' for c in CLASSES
              if aph[c] < rows[low][1][c] - 0.5]
    print(f'threshold {args.chosen}: ' + ('targets met' if not fails else
                                           'MISSED: ' + '; '.join(fails)))
    return 1 if fails else 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
