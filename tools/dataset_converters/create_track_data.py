"""Build the track database of a split from its sequences and their TrackSets.

Example::

    python tools/dataset_converters/create_track_data.py --seq-root data/synthetic/bench/val \
        --tracks work_dirs/main/tracks/val --out work_dirs/trackdata/val --split val

Writes ``<out>/<sequence>.npz`` (see ``ctrl_plugin/track_database/database.py``) and
``<out>/manifest.json`` (what ``TrackDataset`` reads). The auto-labeller's trackdata stage with
its keyed resume: a database built with the same options from the same TrackSet and sequence
is kept (also after a SIGKILL: the manifest is rewritten after every finished sequence and can
be rebuilt from the key files), one built otherwise is redone and named; ``--overwrite``
redoes all; ``--no-gt`` for unlabelled splits. Sequences run in ``--workers`` processes (one
thread each); a progress bar counts sequences.
"""
import argparse
import json
import os
import sys

from ctrl_plugin.utils.cli import non_negative_float, positive_int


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
    from ctrl_plugin.apis.autolabel.stages import build_track_data
    from ctrl_plugin.sequences import read_sequence
    from ctrl_plugin.structures import TrackSet
    seq_dir, track_path, out_path, kw = job
    return build_track_data(read_sequence(seq_dir), TrackSet.load(track_path), out_path, kw)


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    from ctrl_plugin.apis.autolabel.records import recorded_counts
    from ctrl_plugin.apis.autolabel.stage_tool import KeyedJob, run_keyed
    from ctrl_plugin.sequences.sequence_format import INFO_FILE
    from ctrl_plugin.utils.io import atomic_write
    os.makedirs(args.out, exist_ok=True)
    names = sorted(f[:-4] for f in os.listdir(args.tracks) if f.endswith('.npz'))
    if not names:
        raise SystemExit(f'--tracks {args.tracks}: no TrackSet files')
    manifest_path = os.path.join(args.out, 'manifest.json')
    kw = dict(extra_width=args.extra_width, max_points=args.max_points, seed=args.seed,
              with_gt=not args.no_gt)
    jobs = []
    for name in names:
        seq_dir = os.path.join(args.seq_root, name)
        if not os.path.isdir(seq_dir):
            raise FileNotFoundError(f'--seq-root {args.seq_root}: no sequence {name!r}')
        out_path = os.path.join(args.out, f'{name}.npz')
        track_path = os.path.join(args.tracks, f'{name}.npz')
        jobs.append(KeyedJob(name, out_path, kw, (track_path, os.path.join(seq_dir, INFO_FILE)),
                             (seq_dir, track_path, out_path, kw)))

    # the entries recorded by earlier runs (the key files), replaced as sequences finish
    entries = {j.name: recorded_counts(j.out_path) for j in jobs}

    def write_manifest(job=None, entry=None) -> None:
        if job is not None:
            entries[job.name] = entry
        manifest = dict(split=args.split,
                        sequences=[entries[j.name] for j in jobs if entries[j.name].get('name')],
                        meta=dict(kw, seq_root=os.path.abspath(args.seq_root)))
        with atomic_write(manifest_path, 'w') as fh:
            json.dump(manifest, fh, indent=1)

    run_keyed(jobs, build_one, args.workers, overwrite=args.overwrite,
              on_result=write_manifest)
    write_manifest()
    print(f'manifest: {manifest_path}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
