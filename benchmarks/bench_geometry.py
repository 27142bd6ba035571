"""Speed of the geometry kernels at the sizes the pipeline uses (CPU unless --device cuda).

    python benchmarks/bench_geometry.py [--device cpu|cuda] [--repeats 5]

Cases and targets (seconds, median of the repeats, one CPU thread):

* pairwise 3D IoU, 200 × 200 boxes (one tracker association step)          < 0.005
* points-in-boxes count, 110k points × 150 boxes (one PandaSet-size frame)   < 0.15
* ego → world transform of 110k points                                       < 0.02

The tracker issue needs a 200-frame sequence with 200 detections per frame tracked in < 1 s,
and the track database ~150 crops per frame over 200 frames in < 10 s: these targets leave
room for that. Prints a table and exits 1 if a target is missed.
"""
import argparse
import math
import sys
import time

import numpy as np
import torch

from ctrl_plugin.geometry import count_points_in_boxes, iou_3d, transform_points, yaw_pose


def _boxes(rng, n, spread):
    return np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(-1.0, 0.0, n),
                 rng.uniform(1, 5, n), rng.uniform(0.5, 2.5, n), rng.uniform(0.5, 2.0, n),
                 rng.uniform(-math.pi, math.pi, n)]


def _time(fn, repeats):
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        if torch.cuda.is_available():
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main(argv=None) -> int:
    """Run the cases; return 0 when every target is met."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--device', default='cpu')
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    dev = torch.device(args.device)
    a = torch.tensor(_boxes(rng, 200, 60.0), dtype=torch.float32, device=dev)
    b = torch.tensor(_boxes(rng, 200, 60.0), dtype=torch.float32, device=dev)
    boxes = torch.tensor(_boxes(rng, 150, 50.0), dtype=torch.float32, device=dev)
    pts = torch.tensor(np.c_[rng.uniform(-60, 60, (110_000, 2)), rng.uniform(-2, 3, 110_000)],
                       dtype=torch.float32, device=dev)
    pose = yaw_pose(10.0, 5.0, 0.0, 0.3)
    cases = [
        ('3D IoU 200x200', lambda: iou_3d(a, b), 0.005),
        ('points-in-boxes 110k x 150', lambda: count_points_in_boxes(pts, boxes), 0.15),
        ('transform 110k points', lambda: transform_points(pts, pose), 0.02),
    ]
    failed = 0
    print(f'{"case":<30}{"median s":>10}{"target s":>10}  ok   (device {dev})')
    for name, fn, target in cases:
        t = _time(fn, args.repeats)
        ok = t < target
        failed += not ok
        print(f'{name:<30}{t:>10.4f}{target:>10.3f}  {"yes" if ok else "NO"}')
    return 1 if failed else 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
