"""Convert a source dataset into the project's sequence format (one directory per sequence).

Examples::

    # PandaSet (one sequence directory, or a directory of them)
    python tools/dataset_converters/convert_sequences.py pandaset \
        ../shared/data/pandaset_002 --out data/sequences
    # mmdet3d Waymo infos + their point files (points copied; --no-copy-points references them)
    python tools/dataset_converters/convert_sequences.py waymo \
        data/waymo/kitti_format/waymo_infos_val.pkl \
        --points-dir data/waymo/kitti_format/training/velodyne --out data/sequences_waymo_val

Each sequence is written atomically (a temporary directory swapped in when complete); existing
sequences are skipped unless ``--overwrite``. A progress bar counts frames.
"""
import argparse
import os
import sys

from mmengine.utils import ProgressBar

from ctrl_plugin.sequences import (
    FrameData,
    PandaSetReader,
    list_sequences,
    read_waymo_infos,
    write_sequence,
    write_sequence_index,
)


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('source', choices=['pandaset', 'waymo'])
    parser.add_argument('src', help='PandaSet sequence dir (or dir of them) / Waymo info pkl')
    parser.add_argument('--out', required=True, help='output root of sequence directories')
    parser.add_argument('--points-dir', help='Waymo: directory of the lidar_path .bin files')
    parser.add_argument('--no-copy-points', action='store_true',
                        help='Waymo: reference the source point files instead of copying')
    parser.add_argument('--overwrite', action='store_true', help='rewrite existing sequences')
    return parser.parse_args(argv)


def _pandaset_dirs(src: str) -> list:
    if os.path.isfile(os.path.join(src, 'poses.npz')):
        return [src]
    dirs = sorted(os.path.join(src, d) for d in os.listdir(src)
                  if os.path.isfile(os.path.join(src, d, 'poses.npz')))
    if not dirs:
        raise FileNotFoundError(f'{src}: no PandaSet sequence (poses.npz) found')
    return dirs


def _with_progress(frames, bar: ProgressBar):
    for frame in frames:
        yield frame
        bar.update()


def convert_pandaset(src: str, out: str, overwrite: bool) -> list:
    """Convert every PandaSet sequence under ``src``; return the names written."""
    readers = [PandaSetReader(d) for d in _pandaset_dirs(src)]
    existing = set(list_sequences(out)) if os.path.isdir(out) else set()
    todo = [r for r in readers if overwrite or r.name not in existing]
    for r in readers:
        if r not in todo:
            print(f'skip {r.name}: already in {out} (use --overwrite)')
    bar = ProgressBar(sum(len(r) for r in todo))
    written = []
    for reader in todo:
        write_sequence(out, reader.name, _with_progress(reader, bar), reader.metainfo)
        written.append(reader.name)
    print()
    return written


def convert_waymo(info: str, points_dir: str, out: str, overwrite: bool,
                  copy_points: bool) -> list:
    """Convert the sequences of one mmdet3d Waymo info file; return the names written."""
    if not points_dir:
        raise SystemExit('waymo: --points-dir is required')
    sequences = read_waymo_infos(info, points_dir)
    existing = set(list_sequences(out)) if os.path.isdir(out) else set()
    todo = [s for s in sequences if overwrite or s.name not in existing]
    bar = ProgressBar(sum(len(s) for s in todo))
    written = []
    for seq in todo:
        if copy_points:
            frames = (FrameData(f.timestamp, f.ego2world, seq.load_points(i), f.gt, f.sample_idx)
                      for i, f in enumerate(seq.frames))
            write_sequence(out, seq.name, _with_progress(frames, bar), seq.metainfo)
        else:
            write_sequence_index(seq, out)
            for _ in seq.frames:
                bar.update()
        written.append(seq.name)
    print()
    return written


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    if args.source == 'pandaset':
        names = convert_pandaset(args.src, args.out, args.overwrite)
    else:
        names = convert_waymo(args.src, args.points_dir, args.out, args.overwrite,
                              not args.no_copy_points)
    print(f'wrote {len(names)} sequence(s) to {args.out}: {", ".join(names) or "-"}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
