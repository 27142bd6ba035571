"""Temporal-smoothing baseline: smooth every TrackSet of a directory (no points used).

Example::

    python tools/stage_tools/smooth_tracks.py work_dirs/main/tracks/val --out \
        work_dirs/main/smoothed/val

The auto-labeller's proposal stage with smoothing only, and its keyed resume: an output made
with the same window from the same TrackSet is kept, one made otherwise is redone (and
named); ``--overwrite`` redoes all.
"""
import argparse
import os
import sys

from ctrl_plugin.utils.cli import positive_int


def smooth_one(job) -> dict:
    """Smooth one TrackSet file; returns the written counts."""
    from ctrl_plugin.apis.autolabel.records import counts_of
    from ctrl_plugin.apis.autolabel.settings import ProposalSettings
    from ctrl_plugin.apis.autolabel.stages import proposals
    from ctrl_plugin.structures import TrackSet
    in_path, out_path, window = job
    ts = proposals(TrackSet.load(in_path), ProposalSettings(smoothing_window=window))
    ts.save(out_path)
    return counts_of(ts)


def main(argv=None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('tracks', help='directory of <sequence>.npz TrackSets')
    parser.add_argument('--out', required=True)
    parser.add_argument('--window', type=positive_int, default=5, help='boxes per moving window')
    parser.add_argument('--overwrite', action='store_true')
    args = parser.parse_args(argv)
    from ctrl_plugin.apis.autolabel.stage_tool import KeyedJob, run_keyed
    names = sorted(f[:-4] for f in os.listdir(args.tracks) if f.endswith('.npz'))
    if not names:
        raise SystemExit(f'{args.tracks}: no TrackSet files')
    settings = dict(smoothing_window=args.window)
    jobs = []
    for name in names:
        src, dst = os.path.join(args.tracks, name + '.npz'), os.path.join(args.out, name + '.npz')
        jobs.append(KeyedJob(name, dst, settings, (src,), (src, dst, args.window)))
    run_keyed(jobs, smooth_one, 1, overwrite=args.overwrite)
    print(f'smoothed TrackSets in {args.out}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
