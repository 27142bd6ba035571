"""Fingerprints of the tracker's output, to show that a change of the code keeps the tracks.

    python benchmarks/trackset_digest.py --save work_dirs/digest.json      # before a change
    python benchmarks/trackset_digest.py --check work_dirs/digest.json     # after it

Tracks the first ``--sequences`` sequences of each suite (``GT_ROOT,DETECTIONS_DIR``; the
defaults are the main job's bench val detections and the fast-traffic val detections, see
docs/results.md) with five tracker variants (the default, the paper's settings, the default
without the fast pass, GIoU matching, predicted gaps with NMS and a score threshold) and prints
one SHA-256 per (suite, variant) over every track's id, label, frames, boxes, scores, sources
and the TrackSet's metainfo. ``--check`` exits 1 when any digest differs from the file.
"""
import argparse
import hashlib
import json
import sys

import numpy as np

SUITES = ('data/synthetic/bench/val,work_dirs/main/simulated/val/detections',
          'data/synthetic/bench_fast/val,work_dirs/fast/dets/val')


def variants() -> dict:
    """The tracker variants, by name: flat keyword options."""
    from ctrl_plugin.tracking import PAPER_SETTINGS, URBAN_SETTINGS
    return {'default': {}, 'paper': PAPER_SETTINGS, 'urban': URBAN_SETTINGS,
            'giou': dict(match_metric='giou', match_threshold=-0.5),
            'predict_gap': dict(fill_mode='predict', max_fill_gap=5, min_hits=2, nms_iou=0.5,
                                score_threshold=0.2, recent_first=False)}


def digests(suites, num_sequences: int) -> dict:
    """``{'<gt root>:<variant>': sha256}``, printed as they come."""
    from bench_tracker import load_suite  # this folder's tracker benchmark

    from ctrl_plugin.tracking import BidirectionalImmortalTracker, track_sequence
    out = {}
    for suite in suites:
        gt_root, det_root = suite.split(',')
        seqs, dets = (x[:num_sequences] for x in load_suite(gt_root, det_root, nopose=False))
        for name, kw in variants().items():
            h = hashlib.sha256()
            for s, d in zip(seqs, dets):
                ts = track_sequence(d, s.timestamps, s.poses, BidirectionalImmortalTracker(**kw))
                for t in ts:
                    h.update(str(t.track_id).encode())
                    for a in (t.label, t.frame_idx, t.boxes_world, t.scores, t.source):
                        h.update(np.ascontiguousarray(a).tobytes())
                h.update(json.dumps(ts.metainfo, sort_keys=True).encode())
            out[f'{gt_root}:{name}'] = h.hexdigest()
            print(f'{gt_root:<36}{name:<14}{h.hexdigest()[:16]}', flush=True)
    return out


def main(argv=None) -> int:
    """Print (and save or check) the digests; 1 when a checked digest differs."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--suite', action='append', help='GT_ROOT,DETECTIONS_DIR (repeatable)')
    p.add_argument('--sequences', type=int, default=2, help='sequences per suite')
    g = p.add_mutually_exclusive_group()
    g.add_argument('--save', help='write the digests to this JSON file')
    g.add_argument('--check', help='compare with the digests of this JSON file')
    args = p.parse_args(argv)
    got = digests(args.suite or SUITES, args.sequences)
    if args.save:
        with open(args.save, 'w') as f:
            json.dump(got, f, indent=1)
    if args.check:
        with open(args.check) as f:
            want = json.load(f)
        differ = sorted(k for k in set(want) | set(got) if want.get(k) != got.get(k))
        print('identical' if not differ else f'DIFFERENT: {differ}')
        return 1 if differ else 0
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
