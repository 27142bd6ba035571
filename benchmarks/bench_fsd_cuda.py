"""FSD at Waymo size on one accelerator: one training step (forward + loss + backward +
optimiser step) and one inference pass on one synthetic frame, with speed and peak memory.

    python benchmarks/bench_fsd_cuda.py                  # configs/fsd/fsd_waymo_1f.py on CUDA
    python benchmarks/bench_fsd_cuda.py --config configs/fsd/fsd_waymo_9f.py --steps 10
    python benchmarks/bench_fsd_cuda.py --device cpu --config configs/smoke/fsd_smoke.py

Without a CUDA device the default run prints ``SKIPPED`` with the reason and exits 0 (the
numbers are a GPU user's; the CPU numbers are ``benchmarks/bench_detector.py speed``).
``--device cpu`` runs the same measurement on the CPU (how the code path is tested here).

The frame is frame 0 of the synthetic sequence ``--seed`` (the ``bench`` world, generated in
memory: a 64-beam 75 m LiDAR, ~100-150 k points), its points given the config's point
channels: ``x, y, z`` (ego frame, metres), intensity (raw: FSD squashes its ``tanh_dims``
itself), then zeros for the channels our LiDAR has no value for (Waymo's elongation; the
offline configs' time offset 0 = key frame). GT boxes: LiDAR ``(x, y, z_bottom, l, w, h,
yaw)``. Timings are medians of ``--steps`` after ``--warmup`` untimed ones, with the device
synchronised; peak memory is ``torch.cuda.max_memory_allocated`` (CPU: peak resident set
size of the process). No target: the table is the finding.
"""
import argparse
import os
import resource
import sys
import time
from typing import NamedTuple

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class FrameInput(NamedTuple):
    """One frame as the detector takes it: ``points`` float32 ``(N, C)``; ``boxes`` float32
    ``(M, 7)`` LiDAR bottom-centre; ``labels`` int64 ``(M,)``."""

    points: np.ndarray
    boxes: np.ndarray
    labels: np.ndarray


class Timing(NamedTuple):
    """Median seconds per training step and per inference pass, peak memory in GiB."""

    train_s: float
    infer_s: float
    peak_gib: float
    points: int
    boxes: int


def synthetic_frame(seed: int, channels: int) -> FrameInput:
    """Frame 0 of the bench world's sequence ``seed`` with ``channels`` point columns."""
    if channels < 3:
        raise ValueError(f'the config takes {channels} point channels; need at least x, y, z')
    from ctrl_plugin.simulation.generator import generate_frames, preset_config
    frame = next(generate_frames(seed, preset_config('bench')))  # only frame 0 is made
    keep = min(channels, 4)  # x, y, z, intensity (the generator's 5th column is the ring)
    out = np.zeros((len(frame.points), channels), np.float32)
    out[:, :keep] = frame.points[:, :keep]
    gt = frame.gt
    return FrameInput(out, gt.bboxes_3d.astype(np.float32), gt.labels.astype(np.int64))


def _sync(device: str) -> None:
    import torch
    if device.startswith('cuda'):
        torch.cuda.synchronize()


def _median(xs) -> float:
    return float(sorted(xs)[len(xs) // 2])


def measure(config: str, device: str, frame: FrameInput, steps: int, warmup: int) -> Timing:
    """Build the config's model, move it to ``device`` and time training and inference."""
    import torch
    from mmdet3d.registry import MODELS
    from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes
    from mmengine.config import Config
    from mmengine.registry import init_default_scope
    from mmengine.structures import InstanceData

    import ctrl_plugin  # noqa: F401  (registers FSD)
    init_default_scope('mmdet3d')
    torch.manual_seed(0)
    model = MODELS.build(Config.fromfile(config).model).to(device)
    points = torch.from_numpy(frame.points).to(device)

    sample = Det3DDataSample(metainfo=dict(box_type_3d=LiDARInstance3DBoxes))
    gt = InstanceData()
    gt.bboxes_3d = LiDARInstance3DBoxes(torch.from_numpy(frame.boxes).to(device))
    gt.labels_3d = torch.from_numpy(frame.labels).to(device)
    sample.gt_instances_3d = gt  # built once: the timed steps hold only the model's work

    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    model.train()
    if hasattr(model, 'fsd_iteration'):
        model.fsd_iteration = 10 ** 6  # after the top-k warm-up: the steady-state step
    if device.startswith('cuda'):
        torch.cuda.reset_peak_memory_stats()
    train = []
    for k in range(warmup + steps):
        _sync(device)
        start = time.perf_counter()
        losses = model.loss(dict(points=[points]), [sample])
        loss = sum(v for v in losses.values())
        opt.zero_grad()
        loss.backward()
        opt.step()
        _sync(device)
        if k >= warmup:
            train.append(time.perf_counter() - start)
        if not torch.isfinite(loss):
            raise FloatingPointError(f'{config}: the loss is {loss.item()} at step {k}')
    model.eval()
    infer = []
    with torch.no_grad():
        for k in range(warmup + steps):
            _sync(device)
            start = time.perf_counter()
            model.predict(dict(points=[points]), [sample])
            _sync(device)
            if k >= warmup:
                infer.append(time.perf_counter() - start)
    if device.startswith('cuda'):
        peak = torch.cuda.max_memory_allocated() / 2 ** 30
    else:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20
    return Timing(_median(train), _median(infer), peak, len(frame.points), len(frame.boxes))


def main(argv=None) -> int:
    """Entry point: 0 when measured or skipped (no CUDA), an error otherwise."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--config', default=os.path.join(REPO, 'configs/fsd/fsd_waymo_1f.py'))
    parser.add_argument('--device', default='cuda', help='cuda (default), cuda:N or cpu')
    parser.add_argument('--seed', type=int, default=1, help='synthetic sequence seed')
    parser.add_argument('--steps', type=int, default=5, help='timed steps (median reported)')
    parser.add_argument('--warmup', type=int, default=2, help='untimed steps first')
    args = parser.parse_args(argv)
    import torch
    if args.device.startswith('cuda') and not torch.cuda.is_available():
        print(f'SKIPPED: no CUDA device visible (torch {torch.__version__}, '
              f'cuda build {torch.version.cuda}); run it on a GPU machine, or --device cpu')
        return 0
    from mmengine.config import Config
    channels = Config.fromfile(args.config).model.backbone.in_channels
    frame = synthetic_frame(args.seed, channels)
    t = measure(args.config, args.device, frame, args.steps, args.warmup)
    name = torch.cuda.get_device_name(args.device) if args.device.startswith('cuda') else 'CPU'
    print(f'FSD on {name} ({args.config}), one synthetic frame: {t.points:,} points '
          f'x {channels} channels, {t.boxes} GT boxes')
    print(f'| device | training step (s) | inference (s) | peak memory (GiB) |\n|---|---|---|---|\n'
          f'| {name} | {t.train_s:.3f} | {t.infer_s:.3f} | {t.peak_gib:.2f} |')
    print(f'(medians of {args.steps} after {args.warmup} warm-up steps; batch of 1 frame)')
    return 0


if __name__ == '__main__':
    sys.path.insert(0, REPO)
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
