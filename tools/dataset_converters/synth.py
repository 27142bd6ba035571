"""Generate the synthetic benchmark (or the tiny test preset) in the project's format.

Examples::

    # 8 train + 4 val + 4 test sequences × 200 frames
    python tools/dataset_converters/synth.py --preset bench --out data/synthetic
    python tools/dataset_converters/synth.py --preset tiny --out data/synthetic --workers 1

Writes ``<out>/<preset>/<split>/synth_<seed>/``; sequences already there are reused (cache)
unless ``--overwrite``. With ``--workers N`` sequences are generated in N processes (one
torch/OpenMP thread each).
"""
import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor

from ctrl_plugin.simulation import (
    WORLD_PRESETS,
    generate_split,
    preset_config,
    sequence_name,
    sequence_up_to_date,
)
from ctrl_plugin.utils.cli import positive_int
from ctrl_plugin.utils.processes import die_with_parent


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--preset', default='bench', choices=sorted(WORLD_PRESETS))
    parser.add_argument('--out', default='data/synthetic')
    parser.add_argument('--splits', nargs='*', help='default: all splits of the preset')
    parser.add_argument('--frames', type=positive_int, help='override frames per sequence')
    parser.add_argument('--workers', type=positive_int, default=min(2, os.cpu_count() or 1))
    parser.add_argument('--overwrite', action='store_true')
    return parser.parse_args(argv)


def _one(job):
    """Generate one sequence in a worker process (one thread)."""
    import torch
    torch.set_num_threads(1)
    out, preset, split, seed, overwrite, frames = job
    return generate_split(out, preset, [split], overwrite, frames, progress=False,
                          seeds=[seed])


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    cfg = preset_config(args.preset, args.frames)
    splits = args.splits or list(cfg.splits)
    if args.workers <= 1:
        generate_split(args.out, args.preset, splits, args.overwrite, args.frames)
    else:
        from mmengine.utils import ProgressBar
        jobs = []
        for split in splits:
            for seed in cfg.splits[split]:
                dst = os.path.join(args.out, args.preset, split, sequence_name(seed))
                if args.overwrite or not sequence_up_to_date(dst, cfg):
                    jobs.append((args.out, args.preset, split, seed, args.overwrite,
                                 args.frames))
        print(f'{len(jobs)} sequence(s) to generate with {args.workers} workers')
        bar = ProgressBar(len(jobs))
        os.environ['OMP_NUM_THREADS'] = '1'
        with ProcessPoolExecutor(args.workers, initializer=die_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            for _ in pool.map(_one, jobs):
                bar.update()
        print()
    for split in splits:
        root = os.path.join(args.out, args.preset, split)
        print(f'{split}: {len(cfg.splits[split])} sequence(s) in {root}')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
