"""Points-free rescoring baseline: fit on the train split's tracks, apply to TrackSets.

Examples::

    python tools/stage_tools/rescore_tracks.py fit work_dirs/main/tracks/train \
        --seq-root data/synthetic/bench/train --model work_dirs/main/rescorer.pkl
    python tools/stage_tools/rescore_tracks.py apply work_dirs/main/tracks/val \
        --model work_dirs/main/rescorer.pkl --out work_dirs/main/rescored/val

``fit`` labels each training track from the GT of its sequence
(:func:`~ctrl_plugin.postprocess.track_labels`) and trains one classifier per class on
track-level features (:mod:`ctrl_plugin.postprocess.track_rescoring`); ``apply`` needs no
GT. ``crossfit`` rescores the training tracks themselves without scoring a track with a
model that saw it: the sequences are split into ``--folds`` groups, each rescored by a model
fitted on the others (for refiner proposals whose scores must look like those of unseen
data)::

    python tools/stage_tools/rescore_tracks.py crossfit work_dirs/main/tracks/train \
        --seq-root data/synthetic/bench/train --out work_dirs/main/rescored/train \
        [--model work_dirs/main/rescorer.pkl]

The model file is a pickle: load only files you wrote yourself.
"""
import argparse
import os
import pickle
import sys

from ctrl_plugin.postprocess import TrackRescorer, crossfit_rescore, track_labels
from ctrl_plugin.sequences import read_sequence
from ctrl_plugin.structures import TrackSet
from ctrl_plugin.utils.io import atomic_write


def _trackset_files(folder: str):
    """The ``.npz`` file names of a directory of TrackSets (an error when there are none)."""
    if not os.path.isdir(folder):
        raise SystemExit(f'{folder}: no such directory of TrackSets')
    names = sorted(f for f in os.listdir(folder) if f.endswith('.npz'))
    if not names:
        raise SystemExit(f'{folder}: no TrackSet files')
    return names


def _tracksets(folder: str):
    return [(n, TrackSet.load(os.path.join(folder, n))) for n in _trackset_files(folder)]


def _labelled(args):
    """The TrackSets of ``args.tracks`` and their training labels from ``args.seq_root``."""
    if not 0.0 < args.iou <= 1.0:
        raise SystemExit(f'--iou must be in (0, 1], got {args.iou}')
    sets = _tracksets(args.tracks)
    labels = [track_labels(ts, read_sequence(os.path.join(args.seq_root, ts.sequence_name)),
                           args.iou) for _, ts in sets]
    return sets, labels


def _write_model(model: TrackRescorer, labels, path: str) -> None:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with atomic_write(path, 'wb') as fh:
        pickle.dump(model, fh)
    n = sum(len(lab) for lab in labels)
    pos = sum(int(lab.sum()) for lab in labels)
    print(f'rescorer: {n} training tracks ({pos} real objects) -> {path}')


def _save_model(sets, labels, combine: str, path: str) -> None:
    """Fit on every given sequence and write the model."""
    _write_model(TrackRescorer(combine=combine).fit([ts for _, ts in sets], labels), labels,
                 path)


def crossfit(args) -> int:
    """``crossfit``: each fold of sequences rescored by a model fitted on the other folds;
    with ``--model`` also the model fitted on all of them (labels computed once)."""
    sets, labels = _labelled(args)
    try:
        fit = crossfit_rescore([ts for _, ts in sets], labels, folds=args.folds,
                               combine=args.combine)
    except ValueError as err:
        raise SystemExit(f'--folds: {err}') from None
    os.makedirs(args.out, exist_ok=True)
    for (name, _), ts in zip(sets, fit.rescored):
        ts.save(os.path.join(args.out, name))
    print(f'cross-fitted rescoring of {len(sets)} TrackSet(s) ({args.folds} folds) into '
          f'{args.out}')
    if args.model:
        _write_model(fit.model, labels, args.model)
    return 0


def main(argv=None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='cmd', required=True)
    train = argparse.ArgumentParser(add_help=False)  # options of fit and crossfit
    train.add_argument('tracks', help='directory of <sequence>.npz TrackSets (train split)')
    train.add_argument('--seq-root', required=True, help='their GT sequences')
    train.add_argument('--combine', default='product', choices=('track', 'product'),
                       help='box score = p(track) · score (product, chosen on val) or p(track)')
    train.add_argument('--iou', type=float, default=0.3, help='IoU of a real-object track')
    fit = sub.add_parser('fit', parents=[train], help='train on tracks with GT')
    fit.add_argument('--model', required=True, help='output model file (.pkl)')
    cross = sub.add_parser('crossfit', parents=[train],
                           help='rescore training tracks by cross-fitting')
    cross.add_argument('--out', required=True)
    cross.add_argument('--folds', type=int, default=2)
    cross.add_argument('--model', help='also write the model fitted on all the tracks')
    apply = sub.add_parser('apply', help='rescore TrackSets (no GT needed)')
    apply.add_argument('tracks', help='directory of <sequence>.npz TrackSets')
    apply.add_argument('--model', required=True)
    apply.add_argument('--out', required=True)
    apply.add_argument('--overwrite', action='store_true')
    args = parser.parse_args(argv)
    if args.cmd == 'crossfit':
        return crossfit(args)
    if args.cmd == 'fit':
        _save_model(*_labelled(args), args.combine, args.model)
        return 0
    return apply_model(args)


def rescore_one(job) -> dict:
    """Rescore one TrackSet file (the auto-labeller's proposal stage with a rescorer only);
    returns the written counts."""
    from ctrl_plugin.apis.autolabel.records import counts_of
    from ctrl_plugin.apis.autolabel.settings import ProposalSettings
    from ctrl_plugin.apis.autolabel.stages import proposals
    in_path, out_path, model_path = job
    ts = proposals(TrackSet.load(in_path), ProposalSettings(rescorer=model_path))
    ts.save(out_path)
    return counts_of(ts)


def apply_model(args) -> int:
    """``apply``: rescore every TrackSet with the keyed resume (an output made from the same
    model file and TrackSet is kept, one made otherwise is redone and named)."""
    from ctrl_plugin.apis.autolabel.stage_tool import KeyedJob, run_keyed
    with open(args.model, 'rb') as fh:
        model = pickle.load(fh)
    if not isinstance(model, TrackRescorer):
        raise SystemExit(f'{args.model}: not a TrackRescorer model')
    names = [n[:-4] for n in _trackset_files(args.tracks)]  # each job loads its own
    jobs = [KeyedJob(n, os.path.join(args.out, n + '.npz'), 'rescore',
                     (os.path.join(args.tracks, n + '.npz'), args.model),
                     (os.path.join(args.tracks, n + '.npz'), os.path.join(args.out, n + '.npz'),
                      args.model)) for n in names]
    run_keyed(jobs, rescore_one, 1, overwrite=args.overwrite)
    print(f'rescored TrackSets in {args.out} ({model.combine})')
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
