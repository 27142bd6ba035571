"""Test a checkpoint with an mmdet3d/mmengine config (the mmdet3d ``tools/test.py`` CLI).

Example::

    python tools/test.py configs/synthetic/ctrl_refiner_synthetic.py work_dirs/x/epoch_2.pth \
        --cfg-options test_evaluator.out_dir=work_dirs/x/refined
"""
import argparse
import sys

from mmengine.runner import Runner

from ctrl_plugin.apis import load_config, parse_runner_args


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments (mmdet3d's)."""
    parser = argparse.ArgumentParser(description='Test (and evaluate) a model')
    parser.add_argument('config', help='test config file path')
    parser.add_argument('checkpoint', help='checkpoint file')
    parser.add_argument('--work-dir', help='the dir to save logs and metrics')
    return parse_runner_args(parser, argv)


def main(argv=None) -> dict:
    """Entry point; returns the metrics."""
    args = parse_args(argv)
    cfg = load_config(args.config, work_dir=args.work_dir, cfg_options=args.cfg_options,
                      launcher=args.launcher)
    cfg.load_from = args.checkpoint
    runner = Runner.from_cfg(cfg)
    return runner.test()


if __name__ == '__main__':
    metrics = main()
    sys.exit(0 if metrics is not None else 1)
