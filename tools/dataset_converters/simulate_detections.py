"""Write simulated base detections for GT sequences (one ``<sequence>.npz`` each).

Example::

    python tools/dataset_converters/simulate_detections.py data/synthetic/bench/val --out \
        work_dirs/dets/val

Or convert real mmdet3d predictions (a ``DumpResults`` pickle of a test run) instead::

    python tools/dataset_converters/simulate_detections.py data/sequences --from-results \
        results.pkl --out DIR
"""
import argparse
import os
import sys

from mmengine.utils import ProgressBar

from ctrl_plugin.sequences import read_sequences
from ctrl_plugin.sequences.mmdet3d_results import detections_from_results
from ctrl_plugin.simulation import (
    DEFAULT_PRESET,
    DETECTOR_PRESETS,
    SimulatedDetector,
)


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('gt', help='directory of sequences')
    parser.add_argument('--out', required=True)
    parser.add_argument('--preset', default=DEFAULT_PRESET, choices=sorted(DETECTOR_PRESETS),
                        help='detector error model (default v3; waymo_offline_v2, '
                        'waymo_offline: the earlier models)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--from-results', help='mmdet3d results pickle to convert instead')
    return parser.parse_args(argv)


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    sequences = read_sequences(args.gt)
    if not sequences:
        raise SystemExit(f'{args.gt}: no sequences')
    os.makedirs(args.out, exist_ok=True)
    if args.from_results:
        for det in detections_from_results(args.from_results, sequences):
            det.save(os.path.join(args.out, f'{det.sequence_name}.npz'))
    else:
        detector = SimulatedDetector(config=DETECTOR_PRESETS[args.preset], seed=args.seed)
        bar = ProgressBar(len(sequences))
        for seq in sequences:
            detector.detect_sequence(seq).save(os.path.join(args.out, f'{seq.name}.npz'))
            bar.update()
        print()
    print(f'wrote {len(sequences)} detection file(s) to {args.out}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
