"""Temporal-smoothing baseline: smooth every TrackSet of a directory (no points used).

Example::

    python tools/smooth_tracks.py work_dirs/main/tracks/val --out work_dirs/main/smoothed/val
"""
import argparse
import os
import sys

from ctrl_plugin.postprocess import smooth_trackset
from ctrl_plugin.structures import TrackSet
from ctrl_plugin.utils.cli import positive_int


def main(argv=None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('tracks', help='directory of <sequence>.npz TrackSets')
    parser.add_argument('--out', required=True)
    parser.add_argument('--window', type=positive_int, default=5, help='boxes per moving window')
    args = parser.parse_args(argv)
    names = sorted(f for f in os.listdir(args.tracks) if f.endswith('.npz'))
    if not names:
        raise SystemExit(f'{args.tracks}: no TrackSet files')
    os.makedirs(args.out, exist_ok=True)
    for name in names:
        smooth_trackset(TrackSet.load(os.path.join(args.tracks, name)), args.window).save(
            os.path.join(args.out, name))
    print(f'smoothed {len(names)} TrackSet(s) into {args.out}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
