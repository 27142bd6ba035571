"""Auto-labelling throughput per stage and peak memory, on one bench-world sequence of 100, 200
and 400 frames (2 CPU cores by default).

    python benchmarks/bench_autolabel.py      # configs/autolabel/autolabel_synthetic.py
    python benchmarks/bench_autolabel.py --config CONFIG --frames 100 200 --workers 2

The sequences are generated once (the ``bench`` world of val seed 1001 with ``--frames``
frames; cached under ``--work``) and labelled from nothing (a fresh output directory each).
Prints frames/s of every stage, the total and the peak resident memory of this process and its
workers. Target: the cost grows linearly — seconds per frame of the whole run at the longest
sequence at most 1.5× those at the shortest (a constant start-up cost only makes the longer
ones cheaper per frame). Exits 1 when the target is missed.
"""
import argparse
import os
import resource
import shutil
import sys
import time

RATIO_TARGET = 1.5


def peak_rss_gib() -> float:
    """Peak resident memory of this process and of its finished children, GiB (Linux)."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(own, kids) / 2 ** 20


def main(argv=None) -> int:
    """Run the benchmark."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--config', default='configs/autolabel/autolabel_synthetic.py')
    parser.add_argument('--frames', type=int, nargs='+', default=[100, 200, 400])
    parser.add_argument('--work', default='work_dirs/bench_autolabel')
    parser.add_argument('--workers', type=int, default=1)
    args = parser.parse_args(argv)
    os.environ.setdefault('OMP_NUM_THREADS', '2')
    from ctrl_plugin.apis import AutoLabeler
    from ctrl_plugin.simulation import generate_split
    rows = []
    for n in args.frames:
        data = os.path.join(args.work, f'data_{n}')
        generate_split(data, 'bench', ['val'], num_frames=n, progress=False, seeds=[1001])
        seq_root = os.path.join(data, 'bench', 'val')
        out = os.path.join(args.work, f'out_{n}')
        shutil.rmtree(out, ignore_errors=True)
        start = time.perf_counter()
        res = AutoLabeler(args.config, workers=args.workers).run(seq_root, out)
        total = time.perf_counter() - start
        rows.append((n, res, total, peak_rss_gib()))
    stages = list(rows[0][1].stages)
    print(f'\n{"frames":>7}' + ''.join(f'{s[:11]:>12}' for s in stages)
          + f'{"total s":>9}{"frames/s":>9}{"s/frame":>8}{"tracks":>8}{"peak GiB":>9}')
    for n, res, total, rss in rows:
        fps = [n / s.seconds if s.seconds > 0 else float('inf') for s in res.stages.values()]
        print(f'{n:>7}' + ''.join(f'{f:>12.1f}' for f in fps) + f'{total:>9.1f}{n / total:>9.2f}'
              f'{total / n:>8.3f}{res.stages["track"].tracks:>8d}{rss:>9.2f}')
    print('(stage columns: frames/s of that stage; total includes start-up, exports, report)')
    ratio = (rows[-1][2] / rows[-1][0]) / (rows[0][2] / rows[0][0])
    ok = ratio <= RATIO_TARGET
    print(f'target: s/frame at {rows[-1][0]} frames <= {RATIO_TARGET} x s/frame at '
          f'{rows[0][0]} frames: {ratio:.2f} -> {"yes" if ok else "NO"}')
    return 0 if ok else 1


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
