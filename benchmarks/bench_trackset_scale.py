"""Memory and time of loading and evaluating a large TrackSet through
``tools/analysis_tools/evaluate.py``.

    python benchmarks/bench_trackset_scale.py [--boxes 1000000] [--frames 200]

Writes a GT sequence of ``frames`` frames (200 GT boxes per frame, a few points per frame) and
one TrackSet of ``boxes`` boxes (tracks of 50 boxes: ``boxes / frames`` per frame, each near a
GT box or a false positive) into a temporary directory, then runs
``tools/analysis_tools/evaluate.py`` on them
in a child process and reads the child's peak resident memory (``getrusage``) and wall time.
Target: 10⁶ boxes load and evaluate in < 2 GiB and < 30 s (2 CPU cores). Prints a
table; exits 1 when a target is missed.
"""
import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from ctrl_plugin.geometry import world_to_ego_boxes, yaw_pose
from ctrl_plugin.sequences import FrameData, write_sequence
from ctrl_plugin.structures import GTInstances, Track, TrackSet

TARGET_GIB, TARGET_S = 2.0, 30.0
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRACK_LEN, GT_PER_FRAME = 50, 200


def write_inputs(root: str, boxes: int, frames: int, seed: int = 0) -> str:
    """The GT sequence ``scale`` under ``root/gt`` and its TrackSet under ``root/pred``."""
    rng = np.random.default_rng(seed)
    gt_xy = rng.uniform(-70, 70, (GT_PER_FRAME, 2))
    labels = rng.choice(3, GT_PER_FRAME, p=[0.6, 0.3, 0.1])
    sizes = np.array([[4.5, 1.9, 1.6], [0.8, 0.8, 1.75], [1.8, 0.7, 1.7]])
    world = np.c_[gt_xy, np.zeros(GT_PER_FRAME), sizes[labels], rng.uniform(-3, 3, GT_PER_FRAME)]
    poses = [yaw_pose(0.5 * i, 0.0, 0.0, 0.0) for i in range(frames)]

    def frame_data():
        for i in range(frames):
            moved = world.copy()
            moved[:, 0] += 0.3 * i
            ego = world_to_ego_boxes(moved, poses[i])
            gt = GTInstances(ego, labels, [f'g{k}' for k in range(GT_PER_FRAME)],
                             np.full(GT_PER_FRAME, 50))
            yield FrameData(0.1 * i, poses[i], rng.normal(0, 10, (64, 4)).astype(np.float32),
                            gt, i)
    write_sequence(os.path.join(root, 'gt'), 'scale', frame_data(),
                   dict(classes=['Car', 'Pedestrian', 'Cyclist']))
    tracks, n = [], 0
    while n < boxes:
        length = min(TRACK_LEN, boxes - n)
        start = int(rng.integers(0, frames - length + 1))
        f = np.arange(start, start + length)
        g = int(rng.integers(GT_PER_FRAME))
        b = np.repeat(world[[g]], length, axis=0)
        b[:, 0] += 0.3 * f + rng.normal(0, 0.2, length)
        if rng.random() < 0.5:  # a false-positive track somewhere else
            b[:, :2] += rng.uniform(-60, 60, 2)
        tracks.append(Track(f't{len(tracks)}', int(labels[g]), f, b, rng.uniform(0, 1, length)))
        n += length
    os.makedirs(os.path.join(root, 'pred'))
    TrackSet('scale', tracks, frames).save(os.path.join(root, 'pred', 'scale.npz'))
    return root


def main(argv=None) -> int:
    """Run and report; 0 when both targets are met."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--boxes', type=int, default=1_000_000)
    parser.add_argument('--frames', type=int, default=200)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as root:
        write_inputs(root, args.boxes, args.frames)
        size = os.path.getsize(os.path.join(root, 'pred', 'scale.npz')) / 2 ** 20
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, os.path.join(REPO, 'tools', 'evaluate.py'),
                               '--gt', os.path.join(root, 'gt'),
                               '--pred', os.path.join(root, 'pred')],
                              capture_output=True, text=True)
        wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2 ** 20  # KiB → GiB
    if proc.returncode:
        print(proc.stdout[-2000:], proc.stderr[-4000:])
        return 1
    ok_mem, ok_time = peak < TARGET_GIB, wall < TARGET_S
    print(f'| boxes | file MiB | peak memory GiB (target < {TARGET_GIB}) | seconds '
          f'(target < {TARGET_S:.0f}) |')
    print('|---|---|---|---|')
    print(f'| {args.boxes:,} | {size:.0f} | {peak:.2f} {"ok" if ok_mem else "MISSED"} | '
          f'{wall:.1f} {"ok" if ok_time else "MISSED"} |')
    print('(tools/analysis_tools/evaluate.py in a child process: load + per-frame flattening + '
          'AP/APH, inspection and MOT metrics)')
    return 0 if ok_mem and ok_time else 1


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
