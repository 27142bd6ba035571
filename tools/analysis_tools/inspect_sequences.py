"""Print statistics of converted sequences and save BEV pictures of some frames.

Example::

    python tools/analysis_tools/inspect_sequences.py data/sequences --bev-dir work_dirs/inspect \
        --frames 0 40

Prints one row per (sequence, class): frames, duration, points per frame, GT boxes, tracks,
median points per box, LEVEL_2 and empty-box shares; writes ``<bev-dir>/<seq>_<frame>.png``.
"""
import argparse
import json
import os
import sys
from dataclasses import asdict

from ctrl_plugin.sequences import read_sequence
from ctrl_plugin.sequences.sequence_format import list_sequences
from ctrl_plugin.sequences.statistics import format_statistics, sequence_statistics
from ctrl_plugin.visualization import plot_bev


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('root', help='directory of sequence directories')
    parser.add_argument('--sequences', nargs='*', help='names (default: all)')
    parser.add_argument('--bev-dir', help='write BEV PNGs here')
    parser.add_argument('--frames', nargs='*', type=int, default=[0], help='frames to draw')
    parser.add_argument('--json', help='also write the statistics as JSON')
    return parser.parse_args(argv)


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    names = args.sequences or list_sequences(args.root)
    if not names:
        raise SystemExit(f'{args.root}: no sequences found')
    stats = []
    for name in names:
        seq = read_sequence(os.path.join(args.root, name))
        stats.append(sequence_statistics(seq))
        for f in args.frames if args.bev_dir else []:
            if not 0 <= f < len(seq):
                continue
            gt = seq.frames[f].gt
            path = plot_bev(os.path.join(args.bev_dir, f'{name}_{f:03d}.png'),
                            seq.load_points(f), None if gt is None else gt.bboxes_3d,
                            None if gt is None else gt.labels, seq.classes,
                            title=f'{name} frame {f} (ego frame, GT boxes)')
            print(f'wrote {path}')
    print(format_statistics(stats))
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump([asdict(s) for s in stats], fh, indent=1)
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
