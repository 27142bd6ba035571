"""Statistics that the simulated detector presets are tuned to, on the given (train) sequences.

    python tools/analysis_tools/tune_simulated_detector.py data/synthetic/bench/train \
        [--presets waymo_offline waymo_offline_v2] [--max-sequences 3]

Per preset, one table row each (all on the sequences given — tune on **train** seeds only):

* vehicle / pedestrian / cyclist L1 3D AP of the detections (target for vehicles: the
  offline-detector range ≈ 75–80 %);
* the TP / FP score overlap: a detection is a TP when its 3D IoU with a GT box of its class
  in its frame is ≥ 0.5 (0.7 for vehicles), else an FP; ``overlap`` is the overlapping area
  of the two normalised score histograms (20 bins; 0 = separable by score, 1 = identical),
  with the median score of each;
* the FP-born tracks after bidirectional tracking: a track none of whose observed boxes has
  3D IoU ≥ 0.1 with a GT box; the histogram of their observed-box counts (1, 2–4, 5–19,
  20+). With a real detector most FP tracks have many observations.
"""
import argparse
import os
import sys

import numpy as np

from ctrl_plugin.evaluation.functional import (
    detections_eval_set,
    evaluate_detection,
    gt_eval_set,
)
from ctrl_plugin.geometry import iou_3d
from ctrl_plugin.postprocess import observed_gt_iou
from ctrl_plugin.sequences import list_sequences, read_sequence
from ctrl_plugin.simulation import DETECTOR_PRESETS, SimulatedDetector
from ctrl_plugin.tracking import track_sequence

BINS = ((1, 1), (2, 4), (5, 19), (20, 10 ** 9))


def parse_args(argv=None):
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('seq_root', help='directory of (train) sequences with GT')
    parser.add_argument('--presets', nargs='+', default=sorted(DETECTOR_PRESETS),
                        choices=sorted(DETECTOR_PRESETS))
    parser.add_argument('--max-sequences', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    return parser.parse_args(argv)


def score_overlap(tp: np.ndarray, fp: np.ndarray, bins: int = 20) -> float:
    """Overlap of the normalised score histograms of TP and FP detections (0…1)."""
    if not len(tp) or not len(fp):
        return float('nan')
    edges = np.linspace(0, 1, bins + 1)
    h_tp = np.histogram(tp, edges)[0] / len(tp)
    h_fp = np.histogram(fp, edges)[0] / len(fp)
    return float(np.minimum(h_tp, h_fp).sum())


def detection_kinds(seq, dets) -> tuple:
    """Scores of TP and FP detections (see module doc)."""
    tp, fp = [], []
    for frame, det in zip(seq.frames, dets.frames):
        for label in range(3):
            d = det.labels == label
            if not d.any():
                continue
            g = frame.gt.labels == label
            thr = 0.7 if label == 0 else 0.5
            best = (iou_3d(det.bboxes_3d[d], frame.gt.bboxes_3d[g]).max(axis=1) if g.any()
                    else np.zeros(int(d.sum())))
            tp.extend(det.scores[d][best >= thr])
            fp.extend(det.scores[d][best < thr])
    return np.asarray(tp), np.asarray(fp)


def fp_track_observations(seq, trackset) -> list:
    """Observed-box counts of the FP-born tracks (see module doc)."""
    return [len(b) for b in observed_gt_iou(trackset, seq, same_class=False)
            if len(b) and b.max() < 0.1]


def main(argv=None) -> int:
    """Print one row per preset."""
    args = parse_args(argv)
    names = list_sequences(args.seq_root)[:args.max_sequences]
    if not names:
        raise SystemExit(f'no sequences under {args.seq_root}')
    seqs = [read_sequence(os.path.join(args.seq_root, n)) for n in names]
    print(f'{len(seqs)} sequence(s): {", ".join(names)}')
    head = (f'{"preset":<20}{"Car L1":>8}{"Ped L1":>8}{"Cyc L1":>8}{"dets/fr":>9}'
            f'{"overlap":>9}{"med TP":>8}{"med FP":>8}{"FP trk":>8}'
            + ''.join(f'{f"{lo}-{hi}" if hi < 10 ** 9 else f"{lo}+":>8}' for lo, hi in BINS))
    print(head + '\n' + '-' * len(head))
    for preset in args.presets:
        detector = SimulatedDetector(config=DETECTOR_PRESETS[preset], seed=args.seed)
        dets = [detector.detect_sequence(s) for s in seqs]
        res = evaluate_detection(gt_eval_set(seqs), detections_eval_set(seqs, dets))
        tps, fps, fp_obs = [], [], []
        for s, d in zip(seqs, dets):
            tp, fp = detection_kinds(s, d)
            tps.append(tp)
            fps.append(fp)
            fp_obs += fp_track_observations(s, track_sequence(d, s.timestamps, s.poses))
        tp, fp = np.concatenate(tps), np.concatenate(fps)
        fp_obs = np.asarray(fp_obs)
        hist = [int(((fp_obs >= lo) & (fp_obs <= hi)).sum()) for lo, hi in BINS]
        per_frame = sum(len(f) for d in dets for f in d.frames) / sum(len(s) for s in seqs)
        print(f'{preset:<20}' + ''.join(f'{100 * res.ap[(c, 1)]:>8.1f}' for c in (
            'Car', 'Pedestrian', 'Cyclist')) + f'{per_frame:>9.1f}{score_overlap(tp, fp):>9.2f}'
              f'{np.median(tp) if len(tp) else np.nan:>8.2f}'
              f'{np.median(fp) if len(fp) else np.nan:>8.2f}{len(fp_obs):>8d}'
              + ''.join(f'{h:>8d}' for h in hist))
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
