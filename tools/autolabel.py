"""Auto-label LiDAR sequences in one command: detector → tracker → refiner (+TTA) →
post-processing → exports and a report (ctrl_plugin.apis.AutoLabeler).

Examples::

    python tools/autolabel.py configs/autolabel/autolabel_synthetic.py \
        --seq-root data/synthetic/bench/val --out work_dirs/autolabel/val
    python tools/autolabel.py CONFIG --seq-root SEQS --out OUT --resume --workers 2 \
        --cfg-options refiner.tta=False
    torchrun --nproc_per_node 2 tools/autolabel.py CONFIG --seq-root SEQS --out OUT \
        --launcher pytorch          # sequences sharded by rank, the refiner on every rank

    python tools/autolabel.py CONFIG --seq-root SEQS --out OUT --train-root LABELLED
        # first trains the models the config names that do not exist yet (detector,
        # rescorer, refiner) on the labelled sequences, then labels SEQS

``--seq-root`` holds sequences in the project's format (convert PandaSet / mmdet3d Waymo infos
with tools/dataset_converters/convert_sequences.py). ``--resume`` keeps every finished (stage,
sequence) output
whose recorded key still matches (config, upstream outputs) and redoes the rest. A sequence
with bad input is reported and skipped (``--strict``: fail instead). Exit status 0 when every
sequence was labelled, 1 when some failed.
"""
import argparse
import sys

from ctrl_plugin.apis import parse_runner_args
from ctrl_plugin.utils.cli import positive_int


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('config', help='auto-labelling config (configs/autolabel/)')
    parser.add_argument('--seq-root', required=True, help='directory of sequences')
    parser.add_argument('--out', required=True, help='output directory')
    parser.add_argument('--resume', action='store_true',
                        help='keep finished, up-to-date outputs of an earlier run')
    parser.add_argument('--workers', type=positive_int, default=1,
                        help='processes for the per-sequence stages')
    parser.add_argument('--strict', action='store_true', help='fail on the first bad sequence')
    parser.add_argument('--train-root', help='labelled sequences to train the models the '
                        'config names but that do not exist yet (before labelling)')
    return parse_runner_args(parser, argv)


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    from ctrl_plugin.apis import AutoLabeler
    from ctrl_plugin.apis.runner import read_config
    cfg = read_config(args.config, args.cfg_options)
    try:
        labeler = AutoLabeler(cfg, launcher=args.launcher, workers=args.workers,
                              train_root=args.train_root)
    except ValueError as err:
        raise SystemExit(f'{args.config}: {err}') from None
    result = labeler.run(args.seq_root, args.out, resume=args.resume, strict=args.strict)
    if result.quality and result.quality.startswith('no GT'):
        print(f'[autolabel] {result.quality}')
    elif result.quality:
        print(f'[autolabel] quality of every stage on {args.seq_root}:')
        print(result.quality)
    if result.report:
        print(f'[autolabel] report: {result.report} (and report.html)')
    return 1 if result.errors else 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
