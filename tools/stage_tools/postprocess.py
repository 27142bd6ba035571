"""Post-process refined tracks: empty-box removal, TCO and/or headings from motion,
TrackSets in → TrackSets out.

Examples::

    # the config's `postprocess` steps (configs/_base_/track_refiner.py: empty removal, TCO)
    python tools/stage_tools/postprocess.py work_dirs/x/refined/val --seq-root \
        data/synthetic/bench/val \
        --out work_dirs/x/post/val --config configs/synthetic/ctrl_refiner_synthetic.py
    # one step, TCO with one GT box per track (the paper's semi-automatic setting)
    python tools/stage_tools/postprocess.py IN --seq-root SEQS --out OUT --steps tco --gt-base

Steps are TASK_UTILS configs run in order on each sequence (``EmptyBoxRemover``,
``TrackCoherenceOptimizer``, ``HeadingFromMotion``). ``--config`` takes the list
``postprocess`` of an mmdet3d config; ``--steps`` picks steps by short name (``empty``,
``tco``, ``motion``): the config's steps of that type with ``--config``, else the step's
default settings.
The auto-labeller's keyed resume: an output made with the same steps and ``--gt-base`` from
the same input file and sequence is kept, one made otherwise is redone and named
(``--overwrite`` redoes all). One worker process per sequence (``--workers``),
a progress bar counts sequences; ``--json`` writes per-class counts (boxes removed, tracks
registered) and the time per step.
"""
import argparse
import json
import os
import sys
import time
from collections import defaultdict

from ctrl_plugin.utils.cli import positive_int

SHORT = {'empty': dict(type='EmptyBoxRemover', min_points=1),
         'tco': dict(type='TrackCoherenceOptimizer'),
         'motion': dict(type='HeadingFromMotion')}


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('tracks', help='directory of <sequence>.npz TrackSets')
    parser.add_argument('--seq-root', required=True, help='directory of the sequences')
    parser.add_argument('--out', required=True)
    parser.add_argument('--config', help='mmdet3d config with a `postprocess` list of steps')
    parser.add_argument('--steps', help=f'comma-separated short names: {", ".join(SHORT)}; '
                        'with --config, all of its steps of those types (in this order), '
                        'else defaults')
    parser.add_argument('--gt-base', action='store_true',
                        help='TCO: one GT box per track from the sequence GT (semi-automatic)')
    parser.add_argument('--workers', type=positive_int, default=min(2, os.cpu_count() or 1))
    parser.add_argument('--overwrite', action='store_true')
    parser.add_argument('--json', help='write counts and timings here')
    return parser.parse_args(argv)


def load_steps(args) -> list:
    """The step configs from ``--config`` and/or ``--steps``."""
    if not args.config and not args.steps:
        raise SystemExit('give --config (its `postprocess` steps) and/or --steps')
    configured = None
    if args.config:
        from ctrl_plugin.apis.runner import read_config
        cfg = read_config(args.config)
        configured = [dict(s) for s in cfg.get('postprocess') or []]
        if not configured:
            raise SystemExit(f'--config {args.config}: no `postprocess` list of steps')
        if not args.steps:
            return configured
    names = [s.strip() for s in args.steps.split(',') if s.strip()]
    bad = [n for n in names if n not in SHORT]
    if bad or not names:
        raise SystemExit(f'--steps: unknown {bad or names}; choose from {sorted(SHORT)}')
    if configured is None:
        return [dict(SHORT[n]) for n in names]
    out = []
    for n in names:
        match = [s for s in configured if s['type'] == SHORT[n]['type']]
        if not match:
            raise SystemExit(f'--steps {n}: --config {args.config} has no '
                             f'{SHORT[n]["type"]} step')
        out.extend(match)          # every step of that type, in the config's order
    return out


def process_one(job) -> dict:
    """Run every step on one sequence in this process (one thread); returns its stats."""
    import torch
    torch.set_num_threads(1)
    from mmdet3d.registry import TASK_UTILS

    import ctrl_plugin  # noqa: F401  (registers the steps)
    from ctrl_plugin.postprocess import EmptyBoxRemover, TrackCoherenceOptimizer, gt_base_boxes
    from ctrl_plugin.sequences import read_sequence
    from ctrl_plugin.structures import TrackSet
    in_path, seq_dir, out_path, steps, gt_base = job
    trackset = TrackSet.load(in_path)
    seq = read_sequence(seq_dir)
    stats = dict(sequence=seq.name, steps=[])
    for cfg in steps:
        step = TASK_UTILS.build(cfg)
        start = time.perf_counter()
        info = dict(type=cfg['type'])
        if isinstance(step, EmptyBoxRemover):
            res = step.run(trackset, seq)
            trackset = res.trackset
            info.update(removed=res.removed, kept=res.kept, dropped_tracks=res.dropped_tracks)
        elif isinstance(step, TrackCoherenceOptimizer):
            bases = gt_base_boxes(trackset, seq) if gt_base else {}
            res = step.run(trackset, seq, base_boxes=bases)
            trackset = res.trackset
            info.update(tracks=len(res.results), given_boxes=len(bases),
                        track_frames=sum(len(r.boxes) for r in res.results.values()),
                        registered=sum(int(r.reference_row >= 0) for r in res.results.values()),
                        frames_accepted=sum(int(r.accepted.sum()) for r in res.results.values()))
        else:
            trackset = step(trackset, seq)
        info['seconds'] = time.perf_counter() - start
        stats['steps'].append(info)
    trackset.metainfo = dict(trackset.metainfo, postprocess=steps, postprocess_gt_base=gt_base)
    trackset.save(out_path)
    return dict(tracks=len(trackset), boxes=sum(len(t) for t in trackset), stats=stats)


def summarise(all_stats: list) -> dict:
    """Per step: summed counts over the sequences."""
    out = []
    for i, first in enumerate(all_stats[0]['steps'] if all_stats else []):
        total = defaultdict(float)
        per_class = defaultdict(lambda: defaultdict(int))
        for st in all_stats:
            info = st['steps'][i]
            for k, v in info.items():
                if isinstance(v, dict):
                    for c, n in v.items():
                        per_class[k][str(c)] += n
                elif isinstance(v, (int, float)) and not isinstance(v, bool):
                    total[k] += v
        out.append(dict(type=first['type'], **total, **{k: dict(v) for k, v in
                                                          per_class.items()}))
    return dict(sequences=len(all_stats), steps=out)


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    steps = load_steps(args)
    names = sorted(f[:-4] for f in os.listdir(args.tracks) if f.endswith('.npz'))
    if not names:
        raise SystemExit(f'{args.tracks}: no TrackSet files')
    from ctrl_plugin.apis.autolabel.stage_tool import KeyedJob, run_keyed
    from ctrl_plugin.sequences.sequence_format import INFO_FILE
    os.makedirs(args.out, exist_ok=True)
    jobs = []
    for name in names:
        seq_dir = os.path.join(args.seq_root, name)
        if not os.path.isdir(seq_dir):
            raise FileNotFoundError(f'--seq-root {args.seq_root}: no sequence {name!r} for '
                                    f'{args.tracks}/{name}.npz')
        in_path, out_path = (os.path.join(d, f'{name}.npz') for d in (args.tracks, args.out))
        jobs.append(KeyedJob(name, out_path, [steps, args.gt_base],
                             (in_path, os.path.join(seq_dir, INFO_FILE)),
                             (in_path, seq_dir, out_path, steps, args.gt_base)))
    print(f'post-processing with {[s["type"] for s in steps]}'
          f'{" (GT base boxes)" if args.gt_base else ""}:', end=' ')
    stats = []
    run_keyed(jobs, process_one, args.workers, overwrite=args.overwrite,
              on_result=lambda job, res: stats.append(res['stats']))
    summary = summarise(stats)
    for st in summary['steps']:
        print(f'  {st["type"]}: ' + ', '.join(f'{k}={v:.1f}' if isinstance(v, float) else
                                              f'{k}={v}' for k, v in st.items() if k != 'type'))
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump(summary, fh, indent=1)
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
