"""Track-centric refiner: quality against the tracker, and speed / size / memory on CPU.

Quality (from the metric JSONs that ``tools/analysis_tools/evaluate.py --json`` writes)::

    python benchmarks/bench_refiner.py quality --tracks W/tracks/test_eval.json \
        --refined W/refined/test_eval.json --baseline smoothing=W/smoothed/test_eval.json \
        --baseline rescoring=W/rescored/test_eval.json \
        --baseline "smoothing + rescoring=W/smoothed_rescored/test_eval.json"

Targets (meant for the **test** split): for every class, refined L2 APH ≥ the best
points-free baseline + 2 and strict-IoU L2 AP ≥ the best baseline's; vehicle (Car) L2 APH ≥
the tracks + 6. Every class and stage is printed.

Speed::

    python benchmarks/bench_refiner.py speed configs/synthetic/ctrl_refiner_synthetic.py \
        work_dirs/main/refiner/epoch_2.pth --manifest work_dirs/main/trackdata/val/manifest.json \
        --sequence synth_01001 [--threads 2] [--train-iters 5]

Refines one sequence end to end (database read, test pipeline, collate, forward in batches
of the config's test batch size, results to numpy) for the 150 longest tracks and for all
tracks. Target: the 150-track case < 60 s with ``--threads 2`` (2 CPU cores). Also prints the
model's parameters and size, peak resident memory of the process, and, with
``--train-iters``, the training throughput (tracks/s) on the config's training pipeline over
``--train-manifest`` (default ``--manifest``; it needs GT).
Exits 1 when a target is missed.
"""
import argparse
import math
import resource
import sys
import time

QUALITY_GAIN = 6.0  # Car L2 APH points over the tracker
BASELINE_MARGIN = 2.0  # L2 APH points over the best baseline, every class
CLASSES = ('Car', 'Pedestrian', 'Cyclist')
SPEED_TARGET_S = 60.0
SPEED_TRACKS = 150


def quality(args) -> bool:
    """Print the per-class comparison and the targets; True when all hold."""
    from ctrl_plugin.evaluation.functional import load_stage_metrics, stage_table
    stages = load_stage_metrics([f'tracks={args.tracks}', *(args.baseline or []),
                                 f'refined={args.refined}'], '--baseline')
    metrics = dict(stages)
    print(stage_table(stages, reference='tracks'))
    def val(stage: str, key: str) -> float:
        v = metrics[stage].get(key)
        return float('nan') if v is None else float(v)

    base = [n for n, _ in stages if n not in ('tracks', 'refined')]
    gain = 100 * (val('refined', 'Car/L2_3D_APH') - val('tracks', 'Car/L2_3D_APH'))
    ok = gain >= QUALITY_GAIN
    print(f'target: Car L2 APH ≥ tracks + {QUALITY_GAIN:.0f} -> {gain:+.2f} '
          f'({"yes" if ok else "NO"})')
    for cls in CLASSES if base else ():
        if math.isnan(val('tracks', f'{cls}/L2_3D_APH')):
            print(f'target: {cls}: no GT, not scored')
            continue
        best = max(base, key=lambda n: val(n, f'{cls}/L2_3D_APH'))
        margin = 100 * (val('refined', f'{cls}/L2_3D_APH') - val(best, f'{cls}/L2_3D_APH'))
        strict = max(val(n, f'{cls}/L2_3D_AP_strict') for n in base)
        refined_strict = val('refined', f'{cls}/L2_3D_AP_strict')
        s_ok, m_ok = refined_strict >= strict, margin >= BASELINE_MARGIN
        ok = ok and s_ok and m_ok
        print(f'target: {cls} L2 APH ≥ best baseline ({best}) + {BASELINE_MARGIN:.0f} -> '
              f'{margin:+.2f} ({"yes" if m_ok else "NO"}); strict L2 AP '
              f'{100 * refined_strict:.2f} vs best baseline {100 * strict:.2f} '
              f'({"yes" if s_ok else "NO"})')
    return bool(ok)


def _build(config: str, checkpoint: str, manifest: str):
    from mmdet3d.registry import DATASETS, MODELS
    from mmengine.registry import init_default_scope
    from mmengine.runner import load_checkpoint

    from ctrl_plugin.apis.runner import load_config
    cfg = load_config(config)
    init_default_scope('mmdet3d')
    model = MODELS.build(cfg.model)
    load_checkpoint(model, checkpoint, map_location='cpu', logger='silent')
    model.eval()
    ds_cfg = dict(cfg.test_dataloader.dataset, ann_file=manifest)
    return cfg, model, DATASETS.build(ds_cfg)


def speed(args) -> bool:
    """Time refining one sequence; True when the 150-track case is under target."""
    import torch

    from ctrl_plugin.datasets.transforms import collate_tracks
    torch.set_num_threads(args.threads)
    cfg, model, ds = _build(args.config, args.checkpoint, args.manifest)
    params = sum(p.numel() for p in model.parameters())
    print(f'model: {params / 1e6:.2f} M parameters, {params * 4 / 2 ** 20:.1f} MiB float32; '
          f'{args.threads} thread(s)')
    listed = [ds.entry(i) for i in range(len(ds))]  # no database reads
    entries = [i for i, e in enumerate(listed) if not args.sequence or
               e['sequence_name'] == args.sequence]
    if not entries:
        raise SystemExit(f'--sequence {args.sequence}: no track of it in {args.manifest}')
    length = {i: listed[i]['piece'][1] - listed[i]['piece'][0] for i in entries}
    longest = sorted(entries, key=lambda i: -length[i])[:SPEED_TRACKS]
    batch = int(cfg.test_dataloader.get('batch_size', 32))
    print(f'{"case":<14}{"tracks":>7}{"proposals":>10}{"seconds":>9}{"tracks/s":>9}')
    ok = True
    for name, idx in ((f'{SPEED_TRACKS} longest', longest), ('all tracks', entries)):
        start = time.perf_counter()
        with torch.no_grad():
            for s in range(0, len(idx), batch):
                data = model.data_preprocessor(collate_tracks([ds[i] for i in idx[s:s + batch]]),
                                               False)
                model.predict(**data)
        sec = time.perf_counter() - start
        print(f'{name:<14}{len(idx):>7}{sum(length[i] for i in idx):>10}{sec:>9.2f}'
              f'{len(idx) / sec:>9.1f}')
        if name.endswith('longest'):
            ok = sec < SPEED_TARGET_S
    if args.train_iters:
        _train_throughput(cfg, model, args.train_iters, args.train_manifest or args.manifest)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20
    print(f'peak resident memory: {peak:.2f} GiB')
    print(f'target: refine {SPEED_TARGET_S:.0f} s for ~{SPEED_TRACKS} tracks -> '
          f'{"yes" if ok else "NO"}')
    return ok


def _train_throughput(cfg, model, iters: int, manifest: str) -> None:
    import torch
    from mmdet3d.registry import DATASETS

    from ctrl_plugin.datasets.transforms import collate_tracks
    ds = DATASETS.build(dict(cfg.train_dataloader.dataset, ann_file=manifest))
    bs = int(cfg.train_dataloader.batch_size)
    model.train()
    optim = torch.optim.AdamW(model.parameters(), lr=1e-4)
    gen = torch.Generator().manual_seed(0)
    order = torch.randperm(len(ds), generator=gen).tolist()
    seen, start = 0, None
    for it in range(iters + 1):  # the first iteration (file opening) is not timed
        if it == 1:
            start = time.perf_counter()
        data = model.data_preprocessor(collate_tracks(
            [ds[i] for i in order[it * bs:(it + 1) * bs]]), True)
        optim.zero_grad()
        sum(model.loss(**data).values()).backward()
        optim.step()
        seen += bs if it else 0
    sec = time.perf_counter() - start
    print(f'training: {seen / sec:.2f} tracks/s ({sec / iters:.2f} s per batch of {bs}, data '
          f'loading included, one process)')
    model.eval()


def main(argv=None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='mode', required=True)
    q = sub.add_parser('quality')
    q.add_argument('--tracks', required=True)
    q.add_argument('--refined', required=True)
    q.add_argument('--baseline', action='append', metavar='NAME=JSON',
                   help='a points-free baseline and its metric JSON (repeat)')
    s = sub.add_parser('speed')
    s.add_argument('config')
    s.add_argument('checkpoint')
    s.add_argument('--manifest', required=True)
    s.add_argument('--sequence')
    s.add_argument('--threads', type=int, default=2)
    s.add_argument('--train-iters', type=int, default=0)
    s.add_argument('--train-manifest', help='track databases with GT for --train-iters '
                   '(default: --manifest)')
    args = parser.parse_args(argv)
    ok = quality(args) if args.mode == 'quality' else speed(args)
    return 0 if ok else 1


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
