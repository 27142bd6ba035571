"""FSD, the offline base detector: quality against the simulated detector, and speed / size /
memory on CPU.

Quality (runs FSD through mmengine's test loop with ``DumpResults`` on every
``--frame-interval``-th frame of ``--seq-root`` and scores it, and every ``--baseline``
detections directory, on exactly those frames)::

    python benchmarks/bench_fsd.py quality configs/fsd/fsd_synthetic_9f.py \
        work_dirs/fsd/synthetic_9f/epoch_2.pth --seq-root data/synthetic/bench/val \
        --frame-interval 4 \
        --baseline "simulated v2=work_dirs/main/waymo_offline_v2_smoothed_rescored/dets/val" \
        --run "1 frame=configs/fsd/fsd_synthetic_9f.py:work_dirs/fsd/synthetic_1f/epoch_2.pth" \
        --run-option "1 frame:test_dataloader.dataset.neighbour_offsets=[]"

Prints one table per model (L1/L2 AP/APH, strict AP, T-FN / H-FP / H-TP per class) and a
summary of L2 APH. No quality target: the table is the finding.

Speed::

    python benchmarks/bench_fsd.py speed configs/fsd/fsd_synthetic_9f.py CKPT \
        --seq-root data/synthetic/bench/val [--frames 10] [--threads 2] [--train-iters 3]

Per frame on the config's test pipeline (load key + neighbour frames, forward, results):
seconds, points, peak resident memory; parameters and checkpoint size; with ``--train-iters``
seconds per training step (batch of the config). Target: inference ≤ ``SPEED_TARGET_S`` per
frame with 2 threads (what the auto-labelling job needs on 2 cores). Exits 1 when missed.
"""
import argparse
import dataclasses
import os
import resource
import sys
import tempfile
import time

SPEED_TARGET_S = 2.0
CLASSES = ('Car', 'Pedestrian', 'Cyclist')


def _peak_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20


def _cfg(config: str, seq_root: str, frame_interval: int, options: dict = None):
    from ctrl_plugin.apis import load_config
    from ctrl_plugin.apis.runner import without_hooks
    cfg = load_config(config)
    if options:
        cfg.merge_from_dict(options)
    without_hooks(cfg, 'BidirectionalTrackingHook')  # every k-th frame only: nothing to track
    ds = cfg.test_dataloader.dataset
    ds.data_root = seq_root
    ds.frame_interval = frame_interval
    cfg.test_dataloader.num_workers = 0
    cfg.test_dataloader.persistent_workers = False
    return cfg


def predict_frames(config: str, checkpoint: str, seq_root: str, frame_interval: int, sequences,
                   options: dict = None):
    """FSD's detections (``SequenceDetections`` per sequence) on every ``frame_interval``-th
    frame, through mmengine's test loop and ``DumpResults``."""
    import mmengine

    from ctrl_plugin.apis.runner import run_test_loop
    from ctrl_plugin.sequences.mmdet3d_results import detections_from_results
    cfg = _cfg(config, seq_root, frame_interval, options)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'results.pkl')
        cfg.test_evaluator = dict(type='DumpResults', out_file_path=out)
        cfg.work_dir = tmp
        run_test_loop(cfg, checkpoint)
        results = mmengine.load(out)
    return detections_from_results(results, sequences)


def scored_frames(sequences, frame_interval: int):
    """The sequences with GT kept only on every ``frame_interval``-th frame (the others
    unlabelled, so neither their GT nor predictions there are scored)."""
    out = []
    for s in sequences:
        frames = [f if i % frame_interval == 0 else dataclasses.replace(f, gt=None)
                  for i, f in enumerate(s.frames)]
        out.append(dataclasses.replace(s, frames=frames))
    return out


def run_options(specs) -> dict:
    """``NAME:KEY=VALUE`` config overrides per run (values as mmengine's ``--cfg-options``)."""
    from mmengine.config import DictAction
    out = {}
    for spec in specs:
        name, kv = spec.split(':', 1)
        key, value = kv.split('=', 1)
        out.setdefault(name, {})[key] = DictAction._parse_iterable(value)
    return out


def quality(args) -> int:
    """The quality tables (see the module docstring)."""
    from ctrl_plugin.evaluation.functional import detections_eval_set, evaluate_all, gt_eval_set
    from ctrl_plugin.sequences import read_sequences
    from ctrl_plugin.structures import SequenceDetections
    sequences = read_sequences(args.seq_root)
    scored = scored_frames(sequences, args.frame_interval)
    gt = gt_eval_set(scored)
    rows = []
    runs = [('FSD', args.config, args.checkpoint)] + [
        (name, *spec.rsplit(':', 1)) for name, spec in (r.split('=', 1) for r in args.run)]
    options = run_options(args.run_option)
    for name, config, ckpt in runs:
        start = time.perf_counter()
        dets = predict_frames(config, ckpt, args.seq_root, args.frame_interval, sequences,
                              options.get(name))
        seconds = time.perf_counter() - start
        if args.out:
            folder = os.path.join(args.out, name.replace(' ', '_'))
            os.makedirs(folder, exist_ok=True)
            for d in dets:
                d.save(os.path.join(folder, d.sequence_name + '.npz'))
        rows.append((f'{name} ({config})', evaluate_all(gt, detections_eval_set(scored, dets)),
                     seconds))
    for spec in args.baseline:
        name, folder = spec.split('=', 1)
        dets = [SequenceDetections.load(os.path.join(folder, s.name + '.npz'))
                for s in sequences]
        rows.append((f'{name} ({folder})', evaluate_all(gt, detections_eval_set(scored, dets)),
                     None))
    n = sum(len(range(0, len(s.frames), args.frame_interval)) for s in sequences)
    for title, report, seconds in rows:
        extra = f'; {seconds:.0f} s for {n} frames' if seconds is not None else ''
        print(report.table(f'{title} on 1 frame in {args.frame_interval} of '
                           f'{args.seq_root} ({n} frames{extra})'))
        print()
    head = f'{"L2 APH %":<44}' + ''.join(f'{c:>12}' for c in CLASSES)
    print(head + '\n' + '-' * len(head))
    for title, report, _ in rows:
        flat = report.flat()
        print(f'{title[:44]:<44}' + ''.join(f'{100 * flat[f"{c}/L2_3D_APH"]:>12.2f}'
                                           for c in CLASSES))
    return 0


def speed(args) -> int:
    """The speed / size / memory lines (see the module docstring); 1 if the target is missed."""
    import torch
    from mmdet3d.registry import DATASETS, MODELS
    from mmengine.dataset import pseudo_collate
    from mmengine.registry import init_default_scope
    from mmengine.runner import load_checkpoint
    torch.set_num_threads(args.threads)
    init_default_scope('mmdet3d')
    cfg = _cfg(args.config, args.seq_root, 1)
    model = MODELS.build(cfg.model)
    load_checkpoint(model, args.checkpoint, map_location='cpu', strict=True)
    model.eval()
    data = DATASETS.build(cfg.test_dataloader.dataset)
    step = max(1, len(data) // args.frames)
    times, points = [], []
    for i in range(0, step * args.frames, step):
        start = time.perf_counter()
        batch = model.data_preprocessor(pseudo_collate([data[i]]), False)
        with torch.no_grad():
            model(**batch, mode='predict')
        times.append(time.perf_counter() - start)
        points.append(len(batch['inputs']['points'][0]))
    params = sum(p.numel() for p in model.parameters())
    size = os.path.getsize(args.checkpoint) / 2 ** 20
    per_frame = sorted(times)[len(times) // 2]
    print(f'FSD speed on CPU, {args.threads} threads ({args.config})')
    verdict = 'met' if per_frame <= SPEED_TARGET_S else 'MISSED'
    print(f'  inference per frame (median of {len(times)}, load + forward): {per_frame:.2f} s'
          f' (target <= {SPEED_TARGET_S:.1f} s: {verdict})')
    print(f'  input points per frame (key + neighbours, median): '
          f'{sorted(points)[len(points) // 2]}')
    print(f'  parameters: {params:,}; checkpoint {size:.1f} MiB')
    if args.train_iters:
        tcfg = _cfg(args.config, args.train_root or args.seq_root, 1).train_dataloader
        tcfg.dataset.data_root = args.train_root or args.seq_root
        train = DATASETS.build(tcfg.dataset)
        model.train()
        model.fsd_iteration = 10 ** 6
        opt = torch.optim.AdamW(model.parameters(), 1e-4)
        ts = []
        for k in range(args.train_iters):
            idx = [(k * tcfg.batch_size + j) * 7 % len(train) for j in range(tcfg.batch_size)]
            start = time.perf_counter()
            batch = model.data_preprocessor(pseudo_collate([train[j] for j in idx]), True)
            loss = sum(model(**batch, mode='loss').values())
            opt.zero_grad()
            loss.backward()
            opt.step()
            ts.append(time.perf_counter() - start)
        print(f'  training step (batch {tcfg.batch_size}, median of {len(ts)}): '
              f'{sorted(ts)[len(ts) // 2]:.2f} s')
    print(f'  peak resident memory: {_peak_gib():.2f} GiB')
    return 0 if per_frame <= SPEED_TARGET_S else 1


def main(argv=None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='cmd', required=True)
    q = sub.add_parser('quality')
    q.add_argument('config')
    q.add_argument('checkpoint')
    q.add_argument('--seq-root', required=True)
    q.add_argument('--frame-interval', type=int, default=1)
    q.add_argument('--baseline', action='append', default=[], help='NAME=DETECTIONS_DIR')
    q.add_argument('--run', action='append', default=[], help='NAME=CONFIG:CHECKPOINT')
    q.add_argument('--run-option', action='append', default=[],
                   help='NAME:KEY=VALUE config override of the run NAME (FSD: the first)')
    q.add_argument('--out', help='write each model\'s detections here (one folder each)')
    s = sub.add_parser('speed')
    s.add_argument('config')
    s.add_argument('checkpoint')
    s.add_argument('--seq-root', required=True)
    s.add_argument('--train-root', help='training sequences for --train-iters')
    s.add_argument('--frames', type=int, default=10)
    s.add_argument('--threads', type=int, default=2)
    s.add_argument('--train-iters', type=int, default=0)
    args = parser.parse_args(argv)
    return quality(args) if args.cmd == 'quality' else speed(args)


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
