"""Track base detections of many sequences: one TrackSet ``.npz`` per sequence.

Examples::

    python tools/stage_tools/track.py work_dirs/dets/val --seq-root data/synthetic/bench/val \
        --out work_dirs/tracks/val
    torchrun --nproc_per_node 2 tools/stage_tools/track.py DETS --seq-root SEQS --out OUT \
        --launcher pytorch          # sequences sharded by rank

``DETECTIONS`` is a directory of ``<sequence>.npz`` detection files; timestamps and poses come
from the sequences in ``--seq-root``. Sequences whose output already exists are skipped
(resumable; ``--overwrite`` redoes them). Each sequence is tracked in a worker process with
one thread (``--workers``); a progress bar counts sequences.
"""
import argparse
import os
import sys

from ctrl_plugin.utils.cli import positive_int


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('detections', help='directory of <sequence>.npz detections')
    parser.add_argument('--seq-root', required=True, help='directory of the sequences')
    parser.add_argument('--out', required=True)
    parser.add_argument('--workers', type=positive_int, default=min(2, os.cpu_count() or 1))
    parser.add_argument('--overwrite', action='store_true')
    parser.add_argument('--no-fill', action='store_true', help='do not fill gaps')
    parser.add_argument('--no-extend', action='store_true', help='no forward extension')
    parser.add_argument('--no-backtrace', action='store_true', help='no backward pass')
    parser.add_argument('--settings', choices=['default', 'paper'], default='default',
                        help="'paper': the paper's tracker (PAPER_SETTINGS); default: the "
                        'project\'s settings (OFFLINE_SETTINGS)')
    parser.add_argument('--launcher', choices=['none', 'pytorch', 'slurm'], default='none')
    return parser.parse_args(argv)


def tracker_cfg(args) -> dict:
    """Tracker config dict from the flags."""
    from ctrl_plugin.tracking import PAPER_SETTINGS
    base = dict(PAPER_SETTINGS) if args.settings == 'paper' else {}
    return dict(type='BidirectionalImmortalTracker', fill_gaps=not args.no_fill,
                extend_forward=not args.no_extend, backtrace=not args.no_backtrace, **base)


def track_one(job) -> dict:
    """Track one sequence in this process (one thread); returns the written counts."""
    import torch
    torch.set_num_threads(1)
    from ctrl_plugin.apis.autolabel.records import counts_of
    from ctrl_plugin.apis.autolabel.stages import track
    from ctrl_plugin.sequences import read_sequence
    from ctrl_plugin.structures import SequenceDetections, check_detections_match
    det_path, seq_dir, out_path, cfg = job
    seq = read_sequence(seq_dir)
    det = SequenceDetections.load(det_path)
    check_detections_match(det, seq.name, seq.timestamps, f'{det_path} (sequence {seq_dir})')
    ts = track(seq, det, cfg)
    ts.save(out_path)
    return counts_of(ts)


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    from mmengine.dist import get_dist_info

    from ctrl_plugin.apis.autolabel.stage_tool import KeyedJob, run_keyed
    from ctrl_plugin.apis.runner import init_distributed
    from ctrl_plugin.sequences.sequence_format import INFO_FILE
    init_distributed(args.launcher)
    rank, world = get_dist_info()
    names = sorted(f[:-4] for f in os.listdir(args.detections) if f.endswith('.npz'))
    if not names:
        raise SystemExit(f'{args.detections}: no .npz detection files')
    os.makedirs(args.out, exist_ok=True)
    jobs, cfg = [], tracker_cfg(args)
    for name in names[rank::world]:
        seq_dir = os.path.join(args.seq_root, name)
        if not os.path.isdir(seq_dir):
            raise FileNotFoundError(f'--seq-root {args.seq_root}: no sequence {name!r} for '
                                    f'{args.detections}/{name}.npz')
        det_path = os.path.join(args.detections, f'{name}.npz')
        out_path = os.path.join(args.out, f'{name}.npz')
        jobs.append(KeyedJob(name, out_path, cfg, (det_path, os.path.join(seq_dir, INFO_FILE)),
                             (det_path, seq_dir, out_path, cfg)))
    print(f'rank {rank}/{world}: ', end='')
    run_keyed(jobs, track_one, args.workers, overwrite=args.overwrite)
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
