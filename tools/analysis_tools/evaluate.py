"""Score predictions (base detections or tracks) against GT sequences and print one table.

Examples::

    python tools/analysis_tools/evaluate.py --gt data/synthetic/bench/val --pred work_dirs/dets/val
    python tools/analysis_tools/evaluate.py --gt data/sequences --pred work_dirs/tracks \
        --json work_dirs/eval.json --dump-npz work_dirs/npz

``--pred`` is a directory of per-sequence ``.npz`` files: detections
(:class:`~ctrl_plugin.structures.SequenceDetections`) or tracks
(:class:`~ctrl_plugin.structures.TrackSet`, world frame, with MOT metrics); the kind is read
from each file. Sequences without a prediction file count as having no predictions.
"""
import argparse
import json
import os
import sys

from ctrl_plugin.evaluation.functional import (
    detections_eval_set,
    evaluate_all,
    export_npz,
    gt_eval_set,
    json_safe,
    trackset_eval_set,
)
from ctrl_plugin.sequences import read_sequences
from ctrl_plugin.structures import SequenceDetections, TrackSet
from ctrl_plugin.utils.io import npz_members


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--gt', required=True, help='directory of GT sequences')
    parser.add_argument('--pred', required=True, help='directory of prediction .npz files')
    parser.add_argument('--json', help='write every number to this JSON file')
    parser.add_argument('--dump-npz', help='write gt.npz and pred.npz (interchange) here')
    parser.add_argument('--title', default='', help='table title')
    parser.add_argument('--allow-extra', action='store_true',
                        help='warn (instead of failing) when --pred holds files of sequences '
                        'that are not in --gt')
    parser.add_argument('--mot-rules', default='waymo', choices=('waymo', 'motmetrics'),
                        help="MOT mismatch rule and reporting: the official op's (default) "
                        "or py-motmetrics' (the cross-check reference)")
    return parser.parse_args(argv)


def load_predictions(pred_dir: str, sequences, allow_extra: bool = False):
    """Read every sequence's prediction file; returns ('detections'|'tracks', list). A
    prediction file of a sequence that is not in the GT is an error (a warning with
    ``allow_extra``): it would otherwise be left out without a word."""
    if not os.path.isdir(pred_dir):
        raise FileNotFoundError(f'--pred {pred_dir}: no such directory')
    names = {s.name for s in sequences}
    extra = sorted(f[:-4] for f in os.listdir(pred_dir) if f.endswith('.npz')
                   and not f.startswith('.') and f[:-4] not in names)
    if extra:
        msg = (f'--pred {pred_dir}: {len(extra)} prediction file(s) of sequences that are '
               f'not in the GT ({", ".join(extra[:5])}{", ..." if len(extra) > 5 else ""})')
        if not allow_extra:
            raise ValueError(msg + '; pass --allow-extra to evaluate the others anyway')
        print(f'warning: {msg}; not scored')
    kinds, items = set(), []
    for seq in sequences:
        path = os.path.join(pred_dir, f'{seq.name}.npz')
        if not os.path.isfile(path):
            continue
        kind = 'tracks' if 'track_ids' in npz_members(path, 'prediction file') else 'detections'
        kinds.add(kind)
        items.append(TrackSet.load(path) if kind == 'tracks' else SequenceDetections.load(path))
    if len(kinds) > 1:
        raise ValueError(f'--pred {pred_dir}: mixes detection and track files')
    if not items:
        raise FileNotFoundError(f'--pred {pred_dir}: no <sequence>.npz for any GT sequence')
    return kinds.pop(), items


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    sequences = read_sequences(args.gt)
    if not sequences:
        raise SystemExit(f'--gt {args.gt}: no sequences')
    kind, items = load_predictions(args.pred, sequences, args.allow_extra)
    gt = gt_eval_set(sequences)
    pred = (trackset_eval_set(sequences, items) if kind == 'tracks'
            else detections_eval_set(sequences, items))
    report = evaluate_all(gt, pred, with_mot=kind == 'tracks', mot_rules=args.mot_rules)
    title = args.title or f'{kind} of {args.pred} vs {args.gt} ({len(sequences)} sequences)'
    print(report.table(title))
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, 'w') as fh:
            json.dump(json_safe(report.flat()), fh, indent=1, allow_nan=False)
    if args.dump_npz:
        export_npz(gt, os.path.join(args.dump_npz, 'gt.npz'))
        export_npz(pred, os.path.join(args.dump_npz, 'pred.npz'))
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
