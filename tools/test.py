"""Test a checkpoint with an mmdet3d/mmengine config (the mmdet3d ``tools/test.py`` CLI).

Example::

    python tools/test.py configs/synthetic/ctrl_refiner_synthetic.py work_dirs/x/epoch_2.pth \
        --cfg-options test_evaluator.out_dir=work_dirs/x/refined
    python tools/test.py CONFIG CHECKPOINT --tta   # Track TTA (cfg.tta_model, cfg.tta_pipeline)
"""
import argparse
import sys

from mmengine.runner import Runner

from ctrl_plugin.apis import close_process_group, enable_tta, load_config, parse_runner_args


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments (mmdet3d's)."""
    parser = argparse.ArgumentParser(description='Test (and evaluate) a model')
    parser.add_argument('config', help='test config file path')
    parser.add_argument('checkpoint', help='checkpoint file')
    parser.add_argument('--work-dir', help='the dir to save logs and metrics')
    parser.add_argument('--allow-partial-load', action='store_true',
                        help='load a checkpoint whose keys or shapes do not all match the '
                        'model (default: refuse, naming the keys)')
    parser.add_argument('--tta', action='store_true',
                        help='test-time augmentation: cfg.tta_model wraps cfg.model, '
                        'cfg.tta_pipeline replaces the test pipeline')
    return parse_runner_args(parser, argv)


def main(argv=None) -> dict:
    """Entry point; returns the metrics."""
    args = parse_args(argv)
    cfg = load_config(args.config, work_dir=args.work_dir, cfg_options=args.cfg_options,
                      launcher=args.launcher)
    if args.tta:
        enable_tta(cfg)
    cfg.load_from = None          # loaded below, strictly
    from ctrl_plugin.utils.checkpoint import check_checkpoint_file
    check_checkpoint_file(args.checkpoint)  # missing / truncated: said so, not "does not fit"
    runner = Runner.from_cfg(cfg)
    try:
        runner.load_checkpoint(args.checkpoint, strict=not args.allow_partial_load)
    except RuntimeError as err:
        raise SystemExit(f'checkpoint {args.checkpoint} does not fit the model of '
                         f'{args.config} (--allow-partial-load to load it anyway, with a '
                         f'warning):\n{err}') from None
    metrics = runner.test()
    close_process_group()
    return metrics


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main, exit_code=lambda metrics: 0 if metrics is not None else 1))
