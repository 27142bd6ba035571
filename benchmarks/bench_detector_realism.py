"""How a detector errs along a track, beside a real learned detector: the realism benchmark.

    python benchmarks/bench_detector_realism.py                      # v3 on bench train
    python benchmarks/bench_detector_realism.py --preset waymo_offline_v2
    python benchmarks/bench_detector_realism.py --detections DIR --no-targets   # any detector

Computes the error statistics of :mod:`ctrl_plugin.evaluation.functional.detector_errors`
(matching by BEV centre distance, errors in the GT box frame, rms / bias share / rho1 / ma5 per
component over GT tracks with ≥ 10 matched frames, flip rate, score~accuracy, TP-vs-FP AUC,
FP share) of the simulated detector (``--preset``) or of a directory of detection files
(``--detections``) on the given sequences — by default the ``bench`` **train** split (generated
when missing): presets are tuned on train seeds only.

The reference ("real") values are those of PointRCNN detections (the detection files
distributed with AB3DMOT) on the 21 KITTI tracking training sequences against the KITTI
tracking labels, measured with the same definitions by the project (camera coordinates
converted to x forward, y left, z up). KITTI is not Waymo: the **structure** (bias share, rho1,
ma5, anisotropy, score informativeness) is the target; the rms is a scale to stay near.

Targets (Car and Pedestrian; Cyclist with twice the tolerance, :data:`TARGETS`): long and
lat bias share ±0.10, rho1 ±0.12, ma5 ±0.06 of the real value; Car long rms / lat rms ≥ 1.5;
rel_l, rel_w, rel_h bias share ≥ 0.55 and ma5 ≥ 0.88; yaw ma5 ±0.08; flip rate ±0.02;
score~accuracy ±0.15; and the detector's quality in its range, Car L1 3D AP 70–80 %. Exits 1
when a target is missed (``--no-targets``: print only).
"""
import argparse
import os
import sys
from typing import Dict, List, Tuple

from ctrl_plugin.evaluation.functional.detector_errors import (
    COMPONENTS,
    ClassErrorStats,
    detector_error_stats,
)

CLASSES = ('Car', 'Pedestrian', 'Cyclist')
# real detector, per class: component → (rms, bias share, rho1, ma5)
REAL_COMPONENTS: Dict[str, Dict[str, Tuple[float, float, float, float]]] = {
    'Car': dict(long=(0.183, 0.30, 0.51, 0.83), lat=(0.098, 0.17, 0.33, 0.75),
                z=(0.076, 0.31, 0.51, 0.82), rel_l=(0.077, 0.64, 0.44, 0.91),
                rel_w=(0.057, 0.89, 0.37, 0.97), rel_h=(0.060, 0.69, 0.37, 0.92),
                yaw=(0.078, 0.08, 0.12, 0.65)),
    'Pedestrian': dict(long=(0.061, 0.19, 0.59, 0.85), lat=(0.053, 0.19, 0.52, 0.81),
                       z=(0.060, 0.25, 0.41, 0.79), rel_l=(0.228, 0.92, 0.40, 0.98),
                       rel_w=(0.198, 0.94, 0.38, 0.98), rel_h=(0.052, 0.72, 0.24, 0.91),
                       yaw=(0.217, 0.18, 0.36, 0.76)),
    'Cyclist': dict(long=(0.063, 0.09, 0.41, 0.75), lat=(0.043, 0.12, 0.52, 0.76),
                    z=(0.069, 0.30, 0.49, 0.83), rel_l=(0.060, 0.75, 0.42, 0.93),
                    rel_w=(0.198, 0.93, 0.33, 0.98), rel_h=(0.046, 0.76, 0.30, 0.93),
                    yaw=(0.070, 0.10, 0.41, 0.75)),
}
# real detector, per class: (flip rate, score~accuracy, TP-vs-FP AUC, FP share)
REAL_CLASS = {'Car': (0.027, 0.51, 0.91, 0.40), 'Pedestrian': (0.040, 0.06, 0.94, 0.49),
              'Cyclist': (0.001, 0.43, 0.94, 0.70)}
REAL_TRACKS = {'Car': (517, 23920), 'Pedestrian': (140, 8786), 'Cyclist': (36, 1688)}
# tolerance around the real value (Car, Pedestrian; Cyclist twice it)
TARGETS = dict(centre_bias=0.10, centre_rho1=0.12, centre_ma5=0.06, yaw_ma5=0.08, flip=0.02,
               score_accuracy=0.15)
SIZE_MIN_BIAS, SIZE_MIN_MA5, CAR_MIN_ANISOTROPY = 0.55, 0.88, 1.5
CAR_L1_AP = (70.0, 80.0)


def parse_args(argv=None):
    """Command line."""
    from ctrl_plugin.simulation import DEFAULT_PRESET, DETECTOR_PRESETS
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seq-root', default='data/synthetic/bench/train',
                        help='sequences with GT (default: bench train, generated if missing)')
    parser.add_argument('--preset', default=DEFAULT_PRESET, choices=sorted(DETECTOR_PRESETS))
    parser.add_argument('--detections', help='directory of <sequence>.npz detection files '
                        '(instead of simulating --preset)')
    parser.add_argument('--seed', type=int, default=0, help='simulated detector seed')
    parser.add_argument('--max-sequences', type=int, default=None)
    parser.add_argument('--no-targets', action='store_true', help='print only, exit 0')
    return parser.parse_args(argv)


def load(args) -> tuple:
    """Sequences and their detections."""
    from ctrl_plugin.sequences import list_sequences, read_sequence
    from ctrl_plugin.simulation import DETECTOR_PRESETS, SimulatedDetector
    from ctrl_plugin.structures import SequenceDetections
    root = args.seq_root
    if not os.path.isdir(root) and root == 'data/synthetic/bench/train':
        from ctrl_plugin.simulation import generate_split
        generate_split('data/synthetic', 'bench', ['train'])
    names = list_sequences(root)[:args.max_sequences]
    if not names:
        raise SystemExit(f'error: no sequences under {root}')
    seqs = [read_sequence(os.path.join(root, n)) for n in names]
    if args.detections:
        dets = [SequenceDetections.load(os.path.join(args.detections, f'{s.name}.npz'))
                for s in seqs]
    else:
        detector = SimulatedDetector(config=DETECTOR_PRESETS[args.preset], seed=args.seed)
        dets = [detector.detect_sequence(s) for s in seqs]
    return seqs, dets


def frame_records(seqs, dets) -> List[dict]:
    """The per-frame inputs of :func:`detector_error_stats`."""
    out = []
    for seq, det in zip(seqs, dets):
        for i, (frame, d) in enumerate(zip(seq.frames, det.frames)):
            out.append(dict(sequence=seq.name, frame=i, gt_boxes=frame.gt.bboxes_3d,
                            gt_labels=seq.gt_labels(i, CLASSES), gt_ids=frame.gt.track_ids,
                            det_boxes=d.bboxes_3d, det_scores=d.scores, det_labels=d.labels))
    return out


def print_tables(stats: Dict[str, ClassErrorStats]) -> None:
    """Per class: the component table, then the per-class row."""
    for c in CLASSES:
        st = stats[c]
        rt, rb = REAL_TRACKS[c]
        print(f'\n{c} — ours: {st.tracks} tracks, {st.boxes} boxes; real: {rt} tracks, '
              f'{rb} boxes')
        head = f'{"":<8}' + ''.join(f'{f"{m} {w}":>11}' for m in ('rms', 'bias', 'rho1', 'ma5')
                                     for w in ('real', 'ours'))
        print(head + '\n' + '-' * len(head))
        for comp in COMPONENTS:
            ours = st.components[comp]
            real = REAL_COMPONENTS[c][comp]
            vals = (ours.rms, ours.bias, ours.rho1, ours.ma5)
            print(f'{comp:<8}' + ''.join(f'{r:>11.3f}{o:>11.3f}' for r, o in zip(real, vals)))
    print(f'\n{"class":<12}' + ''.join(f'{f"{m} {w}":>14}' for m in (
        'flip', 'score~acc', 'AUC', 'FP share') for w in ('real', 'ours')))
    for c in CLASSES:
        st = stats[c]
        ours = (st.flip_rate, st.score_accuracy, st.auc, st.fp_share)
        print(f'{c:<12}' + ''.join(f'{r:>14.3f}{o:>14.3f}' for r, o in zip(REAL_CLASS[c], ours)))


def check_targets(stats: Dict[str, ClassErrorStats], car_l1_ap: float) -> List[tuple]:
    """``(text, ok)`` per target (see module docstring)."""
    out = []

    def near(name, ours, real, tol):
        out.append((f'{name}: {ours:.3f} vs real {real:.3f} ± {tol:.2f}',
                    bool(abs(ours - real) <= tol)))

    for c in CLASSES:
        k = 2.0 if c == 'Cyclist' else 1.0
        st, real = stats[c], REAL_COMPONENTS[c]
        for comp in ('long', 'lat'):
            o, r = st.components[comp], real[comp]
            near(f'{c} {comp} bias share', o.bias, r[1], k * TARGETS['centre_bias'])
            near(f'{c} {comp} rho1', o.rho1, r[2], k * TARGETS['centre_rho1'])
            near(f'{c} {comp} ma5', o.ma5, r[3], k * TARGETS['centre_ma5'])
        for comp in ('rel_l', 'rel_w', 'rel_h'):
            o = st.components[comp]
            out.append((f'{c} {comp} bias share {o.bias:.3f} >= {SIZE_MIN_BIAS}',
                        bool(o.bias >= SIZE_MIN_BIAS)))
            out.append((f'{c} {comp} ma5 {o.ma5:.3f} >= {SIZE_MIN_MA5}',
                        bool(o.ma5 >= SIZE_MIN_MA5)))
        near(f'{c} yaw ma5', st.components['yaw'].ma5, real['yaw'][3], k * TARGETS['yaw_ma5'])
        near(f'{c} flip rate', st.flip_rate, REAL_CLASS[c][0], k * TARGETS['flip'])
        near(f'{c} score~accuracy', st.score_accuracy, REAL_CLASS[c][1],
             k * TARGETS['score_accuracy'])
    ratio = stats['Car'].components['long'].rms / stats['Car'].components['lat'].rms
    out.append((f'Car long rms / lat rms {ratio:.2f} >= {CAR_MIN_ANISOTROPY}',
                bool(ratio >= CAR_MIN_ANISOTROPY)))
    lo, hi = CAR_L1_AP
    out.append((f'Car L1 3D AP {car_l1_ap:.1f} in [{lo:.0f}, {hi:.0f}]',
                bool(lo <= car_l1_ap <= hi)))
    return out


def main(argv=None) -> int:
    """Print the tables; exit 1 when a target is missed (unless ``--no-targets``)."""
    from ctrl_plugin.evaluation.functional import (
        detections_eval_set,
        evaluate_detection,
        gt_eval_set,
    )
    args = parse_args(argv)
    seqs, dets = load(args)
    what = args.detections or f'simulated detector {args.preset}'
    print(f'{what} on {len(seqs)} sequence(s) of {args.seq_root} '
          f'({sum(len(s) for s in seqs)} frames)')
    stats = detector_error_stats(frame_records(seqs, dets), CLASSES)
    print_tables(stats)
    res = evaluate_detection(gt_eval_set(seqs), detections_eval_set(seqs, dets))
    aps = {c: 100 * res.ap[(c, 1)] for c in CLASSES}
    print('\nL1 3D AP %: ' + ', '.join(f'{c} {aps[c]:.2f}' for c in CLASSES))
    if args.no_targets:
        return 0
    checks = check_targets(stats, aps['Car'])
    print('\ntargets:')
    for text, ok in checks:
        print(f'  {"ok  " if ok else "MISS"} {text}')
    missed = sum(not ok for _, ok in checks)
    print(f'{len(checks) - missed} of {len(checks)} targets met')
    return 1 if missed else 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
