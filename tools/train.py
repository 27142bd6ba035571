"""Train a model with an mmdet3d/mmengine config (the mmdet3d ``tools/train.py`` CLI).

Examples::

    python tools/train.py configs/synthetic/ctrl_refiner_synthetic.py
    python tools/train.py CONFIG --work-dir work_dirs/x --amp --resume --cfg-options a.b=1
    torchrun --nproc_per_node 8 tools/train.py CONFIG --launcher pytorch
"""
import argparse
import sys

from mmengine.config import Config
from mmengine.runner import Runner

from ctrl_plugin.apis import load_config, parse_runner_args


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments (mmdet3d's)."""
    parser = argparse.ArgumentParser(description='Train a model')
    parser.add_argument('config', help='train config file path')
    parser.add_argument('--work-dir', help='the dir to save logs and models')
    parser.add_argument('--amp', action='store_true', help='automatic mixed precision')
    parser.add_argument('--auto-scale-lr', action='store_true', help='scale lr by batch size')
    parser.add_argument('--resume', nargs='?', type=str, const='auto',
                        help='resume from the given checkpoint, or the latest in work-dir')
    return parse_runner_args(parser, argv)


def build_cfg(args) -> Config:
    """The config with the command-line overrides applied."""
    cfg = load_config(args.config, work_dir=args.work_dir, cfg_options=args.cfg_options,
                      launcher=args.launcher)
    if args.amp:
        cfg.optim_wrapper.type = 'AmpOptimWrapper'
        cfg.optim_wrapper.loss_scale = 'dynamic'
    if args.auto_scale_lr:
        cfg.auto_scale_lr = dict(enable=True, base_batch_size=cfg.get(
            'auto_scale_lr', {}).get('base_batch_size', 128))
    if args.resume == 'auto':
        cfg.resume = True
        cfg.load_from = None
    elif args.resume is not None:
        cfg.resume = True
        cfg.load_from = args.resume
    return cfg


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    runner = Runner.from_cfg(build_cfg(args))
    runner.train()
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
