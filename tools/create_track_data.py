"""Build the track database of a split from its sequences and their TrackSets.

Example::

    python tools/create_track_data.py --seq-root data/synthetic/bench/val \
        --tracks work_dirs/main/tracks/val --out work_dirs/trackdata/val --split val

Writes ``<out>/<sequence>.npz`` (see ``ctrl_plugin/track_database/database.py``) and
``<out>/manifest.json`` (what ``TrackDataset`` reads). Each database records the build
options and a key of its TrackSet's bytes; a rerun skips the databases that are current
(resumable, also after a SIGKILL: the manifest is rewritten after every finished sequence, and
a database is recognised by its own record), refuses when a database was built with other
options (``--overwrite`` rebuilds) and rebuilds one whose TrackSet changed; ``--no-gt`` for
unlabelled splits. Sequences run in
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
    from ctrl_plugin.sequences import read_sequence
    from ctrl_plugin.structures import TrackSet
    from ctrl_plugin.track_database import build_sequence_track_data, write_database
    seq_dir, track_path, out_path, kw, key = job
    seq = read_sequence(seq_dir)
    ts = TrackSet.load(track_path)
    records, gt, meta, stats = build_sequence_track_data(seq, ts, **kw)
    entry = dict(name=seq.name, file=os.path.basename(out_path), tracks=stats.tracks,
                 proposals=stats.proposals, points=stats.points)
    # data only in the file and the manifest (two builds of the same input are
    # byte-identical); the timings go to the log
    write_database(out_path, seq.name, records, gt,
                   dict(meta, build_options=kw, input_key=key, manifest_entry=entry))
    return dict(entry, timing=dict(build_seconds=round(stats.build_seconds, 2),
                                   read_seconds=round(stats.read_seconds, 2)))


def recorded(path: str):
    """``(build_options, input_key, manifest_entry)`` a database recorded, or None when the
    file is missing or unreadable (an unfinished or damaged output: rebuilt)."""
    from ctrl_plugin.utils.io import read_npz
    if not os.path.isfile(path):
        return None
    try:
        meta = json.loads(str(read_npz(path, ['meta'], 'track database')['meta']))
    except ValueError as err:
        print(f'{err}: rebuilt')
        return None
    return meta.get('build_options'), meta.get('input_key'), meta.get('manifest_entry')


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    os.makedirs(args.out, exist_ok=True)
    names = sorted(f[:-4] for f in os.listdir(args.tracks) if f.endswith('.npz'))
    if not names:
        raise SystemExit(f'--tracks {args.tracks}: no TrackSet files')
    manifest_path = os.path.join(args.out, 'manifest.json')
    kw = dict(extra_width=args.extra_width, max_points=args.max_points, seed=args.seed,
              with_gt=not args.no_gt)
    from ctrl_plugin.utils.io import atomic_write, content_key
    jobs, entries, stale = [], {}, []
    for name in names:
        out_path = os.path.join(args.out, f'{name}.npz')
        track_path = os.path.join(args.tracks, f'{name}.npz')
        key = content_key([track_path])
        rec = None if args.overwrite else recorded(out_path)
        if rec is not None and rec[0] != kw:
            stale.append(f'{name}.npz: {rec[0]}')
        elif rec is not None and rec[1] == key and rec[2]:
            entries[name] = {k: v for k, v in rec[2].items() if not k.endswith('_seconds')}
            continue
        seq_dir = os.path.join(args.seq_root, name)
        if not os.path.isdir(seq_dir):
            raise FileNotFoundError(f'--seq-root {args.seq_root}: no sequence {name!r}')
        jobs.append((seq_dir, track_path, out_path, kw, key))
    if stale:
        raise SystemExit(f'{args.out}: {len(stale)} database(s) were built with other options '
                         f'than this run ({kw}), e.g. {stale[0]}; rerun with --overwrite to '
                         'rebuild them, or write to another --out (nothing was changed)')
    print(f'{len(jobs)} sequence(s) to build, {len(entries)} already built')

    def write_manifest(res=None) -> None:
        if res is not None:
            res = dict(res)
            timing = res.pop('timing')
            entries[res['name']] = res
            print(f"{res['name']}: {res['tracks']} tracks, {res['proposals']} proposals, "
                  f"{res['points']} points; build {timing['build_seconds']} s, "
                  f"read {timing['read_seconds']} s")
        manifest = dict(split=args.split, sequences=[entries[n] for n in sorted(entries)],
                        meta=dict(kw, seq_root=os.path.abspath(args.seq_root)))
        with atomic_write(manifest_path, 'w') as fh:
            json.dump(manifest, fh, indent=1)

    run_jobs(build_one, jobs, args.workers, on_result=write_manifest)
    write_manifest()
    print(f'manifest: {manifest_path}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
