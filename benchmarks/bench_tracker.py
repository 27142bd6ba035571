"""Tracker speed (always) and quality against the paper's settings (``--quality``).

    python benchmarks/bench_tracker.py                 # speed table, target below
    python benchmarks/bench_tracker.py --quality       # + MOTA / IDS / APH / T-FN tables

**Speed**: a 200-frame sequence of objects moving at constant velocity in 3 classes, detected
with 90 % probability with box noise, plus false positives, ``D`` detections per frame (50, 100,
200, 400), default settings and the paper's; the best of ``REPEATS`` runs. Target: ``D = 200``
tracked in < 1 s (≥ 200 frames/s) on one core, both settings.

**Quality** — suites ``name=GT_DIR,DET_DIR[,nopose][,fast]`` (``--suite``, repeatable; the
defaults need the main job's detections,
``tools/dataset_converters/synth.py --preset bench_crossing`` /
``--preset bench_fast`` + ``tools/dataset_converters/simulate_detections.py`` for the crossing and
fast-traffic
worlds, and the converted PandaSet sequence with simulated detections; paths in
``DEFAULT_SUITES``). ``nopose`` replaces every pose by the identity: tracking in the sensor
frame, where every object moves with the ego's speed relative to the tracker (the protocol of
AB3DMOT on KITTI, which has no ego poses). ``fast`` marks a fast-traffic suite.
Each suite prints MOTA / IDS at LEVEL_2 (best cutoff, official mismatch rule), L2 3D APH,
T-FN and id flicker (the share of GT objects whose track id changes twice within 10 frames) of
the detections, the paper's tracker (``PAPER_SETTINGS``), the default before the fast pass
(``URBAN_SETTINGS``) and the default tracker (``OFFLINE_SETTINGS``); the first suite also the
paper's forward-only / fill / extension ablation. Targets per suite, default against the
paper: IDS summed over the classes ≤ half the paper's, MOTA of every class not lower, T-FN of
every class no higher. Default against the urban default: a fast suite's vehicle IDS ≤ half;
any other suite: no class's IDS higher, MOTA lower or T-FN higher. Exits 1 when a target is
missed.
"""
import argparse
import math
import os
import sys
import time

import numpy as np
import torch

from ctrl_plugin.structures import FrameDetections
from ctrl_plugin.tracking import PAPER_SETTINGS, BidirectionalImmortalTracker, track_sequence
from ctrl_plugin.tracking.settings import URBAN_SETTINGS

TARGET_S = 1.0
FRAMES = 200
REPEATS = 3


def synthetic_detections(per_frame: int, seed: int = 0):
    """Detections of a moving scene with about ``per_frame`` boxes per frame."""
    rng = np.random.default_rng(seed)
    n_obj = int(per_frame / 0.95)
    labels = rng.choice(3, n_obj, p=[0.6, 0.3, 0.1])
    sizes = np.array([[4.5, 1.9, 1.6], [0.8, 0.8, 1.75], [1.8, 0.7, 1.7]])[labels]
    pos = rng.uniform(-100, 100, (n_obj, 2))
    heading = rng.uniform(-math.pi, math.pi, n_obj)
    speed = np.array([10.0, 1.4, 5.0])[labels] * rng.uniform(0, 1, n_obj)
    vel = np.c_[np.cos(heading), np.sin(heading)] * speed[:, None]
    frames = []
    for f in range(FRAMES):
        p = pos + vel * 0.1 * f
        seen = rng.random(n_obj) < 0.9
        boxes = np.c_[p[seen] + rng.normal(0, 0.1, (seen.sum(), 2)), np.zeros(seen.sum()),
                      sizes[seen], heading[seen] + rng.normal(0, 0.03, seen.sum())]
        n_fp = max(0, per_frame - len(boxes))
        fp = np.c_[rng.uniform(-100, 100, (n_fp, 2)), np.zeros(n_fp), sizes[:n_fp],
                   rng.uniform(-math.pi, math.pi, n_fp)]
        frames.append(FrameDetections(np.concatenate([boxes, fp]),
                                      rng.uniform(0.1, 1.0, len(boxes) + n_fp),
                                      np.concatenate([labels[seen], labels[:n_fp]])))
    return frames


def speed_table() -> bool:
    """Print the speed table (default and paper settings); True when the target holds."""
    print(f'{"detections/frame":>17}{"settings":>10}{"seconds":>9}{"frames/s":>10}'
          f'{"tracks":>8}')
    ok = True
    for per_frame in (50, 100, 200, 400):
        frames = synthetic_detections(per_frame)
        stamps = np.arange(FRAMES) * 0.1
        poses = np.repeat(np.eye(4)[None], FRAMES, axis=0)
        for label, kw in (('default', {}), ('paper', PAPER_SETTINGS)):
            times = []
            for _ in range(REPEATS):  # the best of a few runs: other load only adds time
                start = time.perf_counter()
                ts = track_sequence(frames, stamps, poses, BidirectionalImmortalTracker(**kw))
                times.append(time.perf_counter() - start)
            sec = min(times)
            print(f'{per_frame:>17d}{label:>10}{sec:>9.2f}{FRAMES / sec:>10.0f}{len(ts):>8d}')
            if per_frame == 200:
                ok &= sec < TARGET_S
    print(f'target: 200 detections/frame in < {TARGET_S:.0f} s, both settings -> '
          f'{"yes" if ok else "NO"}')
    return ok


PAPER_VARIANTS = {
    'forward only': dict(PAPER_SETTINGS, fill_gaps=False, extend_forward=False,
                         backtrace=False),
    'forward + fill': dict(PAPER_SETTINGS, extend_forward=False, backtrace=False),
    'forward + fill + ext': dict(PAPER_SETTINGS, backtrace=False),
}
PAPER, URBAN, OURS = 'bidirectional, paper', 'default, no fast pass', 'bidirectional, default'
MAIN = 'work_dirs/main/simulated'  # the main job's outputs (tools/run_main.sh)
DEFAULT_SUITES = [
    f'bench val=data/synthetic/bench/val,{MAIN}/val/detections',
    'bench_crossing val=data/synthetic/bench_crossing/val,work_dirs/crossing/dets/val',
    f'bench val, no poses=data/synthetic/bench/val,{MAIN}/val/detections,nopose',
    'bench_fast val=data/synthetic/bench_fast/val,work_dirs/fast/dets/val,fast',
    'bench_fast val, no poses=data/synthetic/bench_fast/val,work_dirs/fast/dets/val,nopose,fast',
    f'pandaset_002=data/sequences,{MAIN}/pandaset/detections',
]
CLASSES = ('Car', 'Pedestrian', 'Cyclist')


def parse_suite(text: str) -> tuple:
    """``name=GT,DETS[,nopose][,fast]`` → ``(name, gt, dets, nopose, fast)``."""
    name, _, rest = text.partition('=')
    parts = rest.split(',')
    flags = parts[2:]
    if not name or len(parts) < 2 or any(f not in ('nopose', 'fast') for f in flags) or len(
            set(flags)) != len(flags):
        raise SystemExit(f'--suite {text!r}: expected name=GT_DIR,DET_DIR[,nopose][,fast]')
    return name, parts[0], parts[1], 'nopose' in flags, 'fast' in flags


def parse_variant(text: str) -> tuple:
    """``NAME=JSON`` → ``(name, tracker kwargs)`` (the defaults with the JSON's changes)."""
    import json
    name, sep, body = text.partition('=')
    try:
        kw = json.loads(body) if sep and name else None
    except json.JSONDecodeError as err:
        raise SystemExit(f'--variant {text!r}: {err}') from None
    if not isinstance(kw, dict):
        raise SystemExit(f'--variant {text!r}: expected NAME={{"argument": value, ...}}')
    BidirectionalImmortalTracker(**kw)  # a wrong argument is refused here, by name
    return name[:24], kw


def load_suite(gt_root: str, det_root: str, nopose: bool) -> tuple:
    """Sequences (poses replaced by the identity with ``nopose``) and their detections."""
    from dataclasses import replace

    from ctrl_plugin.sequences import read_sequences
    from ctrl_plugin.structures import Sequence, SequenceDetections
    seqs = read_sequences(gt_root)
    dets = [SequenceDetections.load(os.path.join(det_root, f'{s.name}.npz')) for s in seqs]
    if nopose:
        seqs = [Sequence(s.name, [replace(f, ego2world=np.eye(4)) for f in s.frames], s.root,
                         s.metainfo) for s in seqs]
    return seqs, dets


def quality_table(name: str, seqs, dets, ablation: bool, fast: bool = False,
                  extra: dict = None) -> list:
    """Print one suite's table; return the target lines ``(text, ok)``."""
    from ctrl_plugin.evaluation.functional import (
        detections_eval_set,
        evaluate_all,
        gt_eval_set,
        trackset_eval_set,
    )
    gt = gt_eval_set(seqs)
    print(f'\n{name} ({len(seqs)} sequences, {sum(len(s) for s in seqs)} frames; L2, %)')
    print(f'{"":<24}' + ''.join(f'{c[:3] + " " + m:>11}' for c in CLASSES
                                for m in ('MOTA', 'IDS', 'APH', 'T-FN%', 'flick%'))
          + f'{"boxes":>9}')
    rep = evaluate_all(gt, detections_eval_set(seqs, dets), with_mot=False)
    row = f'{"detections":<24}'
    for c in CLASSES:
        t_fn = rep.inspection[c].t_fn_pct if c in rep.inspection else float('nan')
        row += f'{"-":>11}{"-":>11}{100 * rep.det_3d.aph[(c, 2)]:>11.2f}{t_fn:>11.2f}' \
               f'{"-":>11}'
    print(row + f'{sum(len(f.scores) for d in dets for f in d.frames):>9d}')
    variants = dict(PAPER_VARIANTS) if ablation else {}
    variants.update(extra or {})
    variants.update({PAPER: PAPER_SETTINGS, URBAN: URBAN_SETTINGS, OURS: {}})
    got = {}
    for label, kw in variants.items():
        tracker = BidirectionalImmortalTracker(**kw)
        tss = [track_sequence(d, s.timestamps, s.poses, tracker) for s, d in zip(seqs, dets)]
        rep = evaluate_all(gt, trackset_eval_set(seqs, tss), with_mot=True)
        got[label] = {c: (rep.mot[c].mota, rep.mot[c].mismatches, rep.inspection[c].t_fn)
                      for c in CLASSES if c in rep.mot}  # classes with GT
        row = f'{label:<24}'
        for c in CLASSES:
            m = rep.mot.get(c)
            if m is None:
                row += ''.join(f'{"-":>11}' for _ in range(5))
                continue
            row += f'{100 * m.mota:>11.2f}{m.mismatches:>11d}' \
                   f'{100 * rep.det_3d.aph[(c, 2)]:>11.2f}{rep.inspection[c].t_fn_pct:>11.2f}' \
                   f'{m.flicker_pct:>11.2f}'
        print(row + f'{sum(len(t) for ts in tss for t in ts):>9d}')
    paper, ours = got[PAPER], got[OURS]
    ids_p, ids_o = (sum(g[c][1] for c in ours) for g in (paper, ours))
    lines = [(f'{name}: IDS {ids_o} <= {ids_p} / 2', ids_o <= ids_p / 2)]
    for c in ours:
        lines.append((f'{name}: {c} MOTA {100 * ours[c][0]:.2f} >= {100 * paper[c][0]:.2f}',
                      ours[c][0] >= paper[c][0]))
        lines.append((f'{name}: {c} T-FN {ours[c][2]} <= {paper[c][2]} GT boxes',
                      ours[c][2] <= paper[c][2]))
    return lines + urban_targets(name, got[URBAN], ours, fast)


def urban_targets(name: str, urban: dict, ours: dict, fast: bool) -> list:
    """The targets of the fast pass against the default before it (``{class: (MOTA, IDS,
    T-FN)}`` each): a fast suite halves the vehicle IDS; any other suite loses nothing."""
    if fast and 'Car' in ours:
        return [(f'{name}: Car IDS {ours["Car"][1]} <= {urban["Car"][1]} / 2 (no fast pass)',
                 ours['Car'][1] <= urban['Car'][1] / 2)]
    lines = []
    for c in ours:
        (m_u, i_u, t_u), (m_o, i_o, t_o) = urban[c], ours[c]
        lines.append((f'{name}: {c} vs no fast pass: IDS {i_o} <= {i_u}, MOTA '
                      f'{100 * m_o:.2f} >= {100 * m_u:.2f}, T-FN {t_o} <= {t_u}',
                      i_o <= i_u and m_o >= m_u and t_o <= t_u))
    return lines

def main(argv=None) -> int:
    """Run the benchmark."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--quality', action='store_true')
    parser.add_argument('--variant', action='append', default=[],
                        help='NAME=JSON: an extra row with these tracker arguments, e.g. '
                        '\'plain 25={"max_speeds": [25, 3, 12], "along_speeds": null}\'')
    parser.add_argument('--suite', action='append', help='name=GT_DIR,DET_DIR[,nopose][,fast] '
                        '(repeatable; default: DEFAULT_SUITES)')
    args = parser.parse_args(argv)
    extra = dict(parse_variant(v) for v in args.variant)
    torch.set_num_threads(1)
    ok = speed_table()
    if args.quality:
        lines = []
        for k, text in enumerate(args.suite or DEFAULT_SUITES):
            name, gt, dets, nopose, fast = parse_suite(text)
            lines += quality_table(name, *load_suite(gt, dets, nopose), ablation=k == 0,
                                   fast=fast, extra=extra)
        print('\ntargets (default vs paper settings):')
        for text, good in lines:
            print(f'  {text} -> {"yes" if good else "NO"}')
        ok &= all(good for _, good in lines)
    return 0 if ok else 1


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
