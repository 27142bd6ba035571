"""Print one table comparing pipeline stages from the metric JSON files of
``tools/analysis_tools/evaluate.py --json`` (flat ``<Class>/<metric>`` keys: fractions in [0, 1],
except the
``*_%`` inspection keys, already percentages). Everything is printed in percent.

Example::

    python tools/analysis_tools/compare_results.py \
        --stage "base detections=work_dirs/main/dets/val_eval.json" \
        --stage "tracks=work_dirs/main/tracks/val_eval.json" \
        --stage "refined=work_dirs/main/refined/val_eval.json" --reference tracks
"""
import argparse
import sys

from ctrl_plugin.evaluation.functional import load_stage_metrics, stage_table


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--stage', action='append', required=True, metavar='NAME=JSON',
                        help='a stage and its metric JSON (repeat, in pipeline order)')
    parser.add_argument('--reference', help='stage to print L2 APH differences against')
    parser.add_argument('--title', default='pipeline stages, L1/L2 3D AP/APH (%)')
    return parser.parse_args(argv)


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    stages = load_stage_metrics(args.stage)
    if args.reference and args.reference not in dict(stages):
        raise SystemExit(f'--reference {args.reference!r} is not one of the stages '
                         f'{[n for n, _ in stages]}')
    print(stage_table(stages, args.reference, args.title))
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
