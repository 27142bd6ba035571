"""Build the track database of a split from its sequences and their TrackSets.

Example::

    python tools/create_track_data.py --seq-root data/synthetic/bench/val \
        --tracks work_dirs/main/tracks/val --out work_dirs/trackdata/val --split val

Writes ``<out>/<sequence>.npz`` (see ``ctrl_plugin/trackdata/track_database.py``) and
``<out>/manifest.json`` (what ``TrackDataset`` reads). Sequences already built are skipped
(resumable) unless ``--overwrite``; ``--no-gt`` for unlabelled splits. Sequences run in
``--workers`` processes (one thread each); a progress bar counts sequences; the build and read
times are printed per sequence.
"""
import argparse
import json
import os
import sys

from ctrl_plugin.utils.cli import non_negative_float, positive_int
from ctrl_plugin.utils.processes import run_jobs


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seq-root', required=True)
    parser.add_argument('--tracks', required=True, help='directory of <sequence>.npz TrackSets')
    parser.add_argument('--out', required=True)
    parser.add_argument('--split', default='train')
    parser.add_argument('--extra-width', type=non_negative_float, default=2.0,
                        help='total expansion of l, w, h for the crop, metres')
    parser.add_argument('--max-points', type=positive_int, default=1024)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--no-gt', action='store_true')
    parser.add_argument('--workers', type=positive_int, default=min(2, os.cpu_count() or 1))
    parser.add_argument('--overwrite', action='store_true')
    return parser.parse_args(argv)


def build_one(job) -> dict:
    """Build one sequence's database in this process; returns its manifest entry."""
    import torch
    torch.set_num_threads(1)
    import ctrl_plugin  # noqa: F401
    from ctrl_plugin.data import read_sequence
    from ctrl_plugin.structures import TrackSet
    from ctrl_plugin.trackdata import build_sequence_track_data, write_database
    seq_dir, track_path, out_path, kw = job
    seq = read_sequence(seq_dir)
    ts = TrackSet.load(track_path)
    records, gt, meta, stats = build_sequence_track_data(seq, ts, **kw)
    write_database(out_path, seq.name, records, gt, meta)
    return dict(name=seq.name, file=os.path.basename(out_path), tracks=stats.tracks,
                proposals=stats.proposals, points=stats.points,
                build_seconds=round(stats.build_seconds, 2),
                read_seconds=round(stats.read_seconds, 2))


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    os.makedirs(args.out, exist_ok=True)
    names = sorted(f[:-4] for f in os.listdir(args.tracks) if f.endswith('.npz'))
    if not names:
        raise SystemExit(f'--tracks {args.tracks}: no TrackSet files')
    manifest_path = os.path.join(args.out, 'manifest.json')
    old = {}
    if os.path.isfile(manifest_path):
        from ctrl_plugin.trackdata import read_manifest
        try:
            old = {e['name']: e for e in read_manifest(manifest_path)['sequences']}
        except ValueError as err:
            if not args.overwrite:
                raise SystemExit(f'{err}; rerun with --overwrite to rebuild the split') from None
    kw = dict(extra_width=args.extra_width, max_points=args.max_points, seed=args.seed,
              with_gt=not args.no_gt)
    jobs, entries = [], {}
    for name in names:
        out_path = os.path.join(args.out, f'{name}.npz')
        if os.path.isfile(out_path) and name in old and not args.overwrite:
            entries[name] = old[name]
            continue
        seq_dir = os.path.join(args.seq_root, name)
        if not os.path.isdir(seq_dir):
            raise FileNotFoundError(f'--seq-root {args.seq_root}: no sequence {name!r}')
        jobs.append((seq_dir, os.path.join(args.tracks, f'{name}.npz'), out_path, kw))
    print(f'{len(jobs)} sequence(s) to build, {len(entries)} already built')
    results = run_jobs(build_one, jobs, args.workers)
    for res in results:
        entries[res['name']] = res
        print(f"{res['name']}: {res['tracks']} tracks, {res['proposals']} proposals, "
              f"{res['points']} points; build {res['build_seconds']} s, "
              f"read {res['read_seconds']} s")
    manifest = dict(split=args.split, sequences=[entries[n] for n in sorted(entries)],
                    meta=dict(kw, seq_root=os.path.abspath(args.seq_root)))
    from ctrl_plugin.utils.io import atomic_write
    with atomic_write(manifest_path, 'w') as fh:
        json.dump(manifest, fh, indent=1)
    print(f'manifest: {manifest_path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
