"""Learned base detectors (FSD, any mmdet3d detector config): quality against the simulated
detector, and speed / size / memory on CPU.

Quality (runs each model through mmengine's test loop with ``DumpResults`` on every
``--frame-interval``-th frame of ``--seq-root`` and scores it, and every ``--baseline``
detections directory, on exactly those frames)::

    python benchmarks/bench_detector.py quality configs/base_detectors/pointpillars_synthetic.py \
        work_dirs/pointpillars/epoch_2.pth --seq-root data/synthetic/bench/val \
        --frame-interval 4 --name PointPillars \
        --baseline "simulated=work_dirs/main/simulated/val/detections" \
        --run "FSD 1 frame=configs/fsd/fsd_synthetic_9f.py:work_dirs/fsd/synthetic_1f/epoch_3.pth" \
        --run-option "FSD 1 frame:test_dataloader.dataset.neighbour_offsets=[]" \
        --json work_dirs/pointpillars/val.json --targets

Prints one table per model (L1/L2 AP/APH, strict AP, T-FN / H-FP / H-TP per class) and a
summary of L2 AP / APH and Car APH/AP. ``--targets``: exits 1 unless the first model meets
the base-detector targets (``TARGETS``: L2 APH per class and Car APH/AP, the heading check).
``--json`` writes every row's summary (for tables and learning curves).

Summary of earlier ``--json`` files (one row per model row; ``LABEL=`` renames a file's rows),
with the targets each row misses and which rows meet each target::

    python benchmarks/bench_detector.py summary "seed 0=work_dirs/fsd/e3_seed0_test.json" \
        "seed 1=work_dirs/fsd/e3_seed1_test.json" [--targets]

``--targets``: exits 1 unless some row meets every target.

Speed::

    python benchmarks/bench_detector.py speed configs/fsd/fsd_synthetic_9f.py CKPT \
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
from typing import Optional

SPEED_TARGET_S = 2.0
CLASSES = ('Car', 'Pedestrian', 'Cyclist')
# the first learned base detector good enough to start the chain: L2 APH (fraction) per class,
# and Car L2 APH / AP (headings learned: a flipped heading halves APH)
TARGETS = dict(Car=0.50, Pedestrian=0.35, Cyclist=0.25)
CAR_APH_OVER_AP = 0.9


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
    """The model's detections (``SequenceDetections`` per sequence) on every ``frame_interval``-th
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
    first = args.name or os.path.splitext(os.path.basename(args.config))[0]
    runs = [(first, args.config, args.checkpoint)] + [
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
    summaries = [summary(title, report.flat(), seconds, n) for title, report, seconds in rows]
    print(summary_table(summaries))
    if args.json:
        import json

        from ctrl_plugin.utils.io import atomic_write
        with atomic_write(args.json, 'w') as f:
            json.dump(dict(seq_root=args.seq_root, frame_interval=args.frame_interval,
                           rows=summaries), f, indent=1)
    if args.targets:
        missed = missed_targets(summaries[0])
        print(f'targets for {summaries[0]["name"]}: ' +
              ('met' if not missed else 'MISSED: ' + '; '.join(missed)))
        return 1 if missed else 0
    return 0


def summary(name: str, flat: dict, seconds, frames: int) -> dict:
    """One row's L2 AP / APH per class (%), Car APH/AP and seconds per frame."""
    row = dict(name=name, frames=frames,
               seconds_per_frame=None if seconds is None else seconds / max(frames, 1))
    for c in CLASSES:
        row[f'{c}/AP'] = 100 * flat[f'{c}/L2_3D_AP']
        row[f'{c}/APH'] = 100 * flat[f'{c}/L2_3D_APH']
    row['Car/APH_over_AP'] = row['Car/APH'] / row['Car/AP'] if row['Car/AP'] > 0 else 0.0
    return row


def summary_table(rows, extra: Optional[dict] = None) -> str:
    """The summary rows as a markdown table; ``extra``: more columns, header → one string
    per row."""
    extra = extra or {}
    cols = [f'{c} {m}' for c in CLASSES for m in ('AP', 'APH')]
    out = ['| L2 % | ' + ' | '.join(cols + ['Car APH/AP', 's / frame', *extra]) + ' |',
           '|---|' + '---|' * (len(cols) + 2 + len(extra))]
    for k, r in enumerate(rows):
        vals = [f'{r[f"{c}/{m}"]:.2f}' for c in CLASSES for m in ('AP', 'APH')]
        spf = '' if r['seconds_per_frame'] is None else f'{r["seconds_per_frame"]:.2f}'
        more = ''.join(f' {v[k]} |' for v in extra.values())
        out.append(f'| {r["name"]} | ' + ' | '.join(vals) +
                   f' | {r["Car/APH_over_AP"]:.2f} | {spf} |' + more)
    return '\n'.join(out)


TARGET_NAMES = tuple(f'{c} APH' for c in TARGETS) + ('Car APH/AP',)


def targets_met(row: dict) -> dict:
    """``TARGET_NAMES`` → whether ``row`` meets it; a class without a value (no GT in the
    frames scored: NaN) does not, since nothing shows it met."""
    met = {f'{c} APH': bool(row[f'{c}/APH'] >= 100 * t) for c, t in TARGETS.items()}
    met['Car APH/AP'] = bool(row['Car/APH_over_AP'] >= CAR_APH_OVER_AP)
    return met


def missed_targets(row: dict) -> list:
    """The base-detector targets ``row`` misses (:func:`targets_met`), with the values; empty:
    all met."""
    met = targets_met(row)
    missed = [f'{c} L2 APH {row[f"{c}/APH"]:.2f} < {100 * t:.0f}'
              for c, t in TARGETS.items() if not met[f'{c} APH']]
    if not met['Car APH/AP']:
        missed.append(f'Car APH/AP {row["Car/APH_over_AP"]:.2f} < {CAR_APH_OVER_AP}')
    return missed


def read_summaries(specs) -> list:
    """The rows of ``--json`` files given as ``[LABEL=]PATH``: a label names the file's row
    (``LABEL: name`` where the file holds several); each row gains ``split`` (the basename of
    the file's ``seq_root``). Unreadable files and rows without the summary keys raise
    ``ValueError`` naming the file."""
    import json
    out = []
    for spec in specs:
        label, path = spec.split('=', 1) if '=' in spec else (None, spec)
        try:
            with open(path) as f:
                data = json.load(f)
            rows, split = data['rows'], os.path.basename(os.path.normpath(data['seq_root']))
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ValueError(f'{path}: not a bench_detector --json file ({e})') from e
        for r in rows:
            missing = [k for k in ('name', 'Car/APH_over_AP', 'seconds_per_frame') +
                       tuple(f'{c}/{m}' for c in CLASSES for m in ('AP', 'APH')) if k not in r]
            if missing:
                raise ValueError(f'{path}: row {r.get("name")!r} lacks {", ".join(missing)}')
            name = r['name'] if label is None else (
                label if len(rows) == 1 else f'{label}: {r["name"]}')
            out.append(dict(r, name=name, split=split))
    return out


def summarize(args) -> int:
    """The summary of ``--json`` files (see the module docstring)."""
    rows = read_summaries(args.files)
    met = [targets_met(r) for r in rows]
    missed = [', '.join(t for t, ok in m.items() if not ok) or 'none' for m in met]
    print(summary_table(rows, {'split': [r['split'] for r in rows], 'targets missed': missed}))
    print()
    meets_all = [r['name'] for r, m in zip(rows, met) if all(m.values())]
    for t in TARGET_NAMES:
        names = [r['name'] for r, m in zip(rows, met) if m[t]]
        print(f'{t}: met by {"; ".join(names) if names else "none"}')
    print(f'every target: met by {"; ".join(meets_all) if meets_all else "none"}')
    return 1 if args.targets and not meets_all else 0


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
    print(f'Detector speed on CPU, {args.threads} threads ({args.config})')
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
        if hasattr(model, 'fsd_iteration'):
            model.fsd_iteration = 10 ** 6  # FSD: after its top-k warm-up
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
                   help='NAME:KEY=VALUE config override of the run NAME (--name: the first)')
    q.add_argument('--name', help='the first model\'s row name (default: the config\'s name)')
    q.add_argument('--json', help='write the summary rows here')
    q.add_argument('--targets', action='store_true',
                   help='exit 1 unless the first model meets TARGETS and CAR_APH_OVER_AP')
    q.add_argument('--out', help='write each model\'s detections here (one folder each)')
    m = sub.add_parser('summary')
    m.add_argument('files', nargs='+', help='[LABEL=]JSON written by quality --json')
    m.add_argument('--targets', action='store_true',
                   help='exit 1 unless some row meets every target')
    s = sub.add_parser('speed')
    s.add_argument('config')
    s.add_argument('checkpoint')
    s.add_argument('--seq-root', required=True)
    s.add_argument('--train-root', help='training sequences for --train-iters')
    s.add_argument('--frames', type=int, default=10)
    s.add_argument('--threads', type=int, default=2)
    s.add_argument('--train-iters', type=int, default=0)
    args = parser.parse_args(argv)
    return dict(quality=quality, summary=summarize, speed=speed)[args.cmd](args)


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
