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

from ctrl_plugin.apis import close_process_group, load_config, parse_runner_args


def parse_args(argv=None) -> argparse.Namespace:
    """Command-line arguments (mmdet3d's)."""
    parser = argparse.ArgumentParser(description='Train a model')
    parser.add_argument('config', help='train config file path')
    parser.add_argument('--work-dir', help='the dir to save logs and models')
    parser.add_argument('--amp', action='store_true', help='automatic mixed precision')
    parser.add_argument('--auto-scale-lr', action='store_true', help='scale lr by batch size')
    parser.add_argument('--resume', nargs='?', type=str, const='auto',
                        help='resume from the given checkpoint, or the latest in work-dir')
    parser.add_argument('--allow-partial-load', action='store_true',
                        help='start from (load_from / --resume) a checkpoint whose keys or '
                        'shapes do not all match the model (default: refuse, naming them)')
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


def check_start(runner: Runner, cfg: Config, allow_partial: bool) -> None:
    """Refuse, before training, a checkpoint the run would start from (``load_from``, an
    explicit ``--resume`` path, or the latest one in the work dir for ``--resume``) that is
    missing, truncated, or of another model (keys / shapes; ``allow_partial`` lets a
    ``load_from`` of another model through, as mmengine's non-strict load would)."""
    import torch
    from mmengine.runner import find_latest_checkpoint

    from ctrl_plugin.utils.checkpoint import check_checkpoint_file, state_mismatch
    path, what = cfg.get('load_from'), 'load_from'
    if cfg.get('resume'):
        what = '--resume'
        if path is None:
            path = find_latest_checkpoint(runner.work_dir)
            what = f'--resume (the latest checkpoint in {runner.work_dir})'
    if path is None:
        return
    check_checkpoint_file(path, what)
    # memory-mapped: only the tensor headers are read for the comparison, not the weights
    state = torch.load(path, map_location='cpu', weights_only=False, mmap=True)
    diff = state_mismatch(state, runner.model)
    if diff and (cfg.get('resume') or not allow_partial):
        hint = '' if cfg.get('resume') else ' (--allow-partial-load to start from it anyway)'
        raise ValueError(f'{what} {path} does not fit the model of {cfg.filename}: '
                         f'{diff.describe()}{hint}')
    if cfg.get('resume'):
        check_epoch_boundary(runner, state.get('meta', {}), f'{what} {path}')


def check_epoch_boundary(runner: Runner, meta: dict, what: str) -> None:
    """Refuse to resume an epoch-based training from a checkpoint saved inside an epoch
    (``default_hooks.checkpoint.by_epoch=False``): mmengine's ``EpochBasedTrainLoop``
    restarts the interrupted epoch at its first batch, so the steps already done in it would
    run twice and the schedule would overrun its end without a word. ``meta`` is the
    checkpoint's (``epoch``: epochs finished, ``iter``: steps finished)."""
    from mmengine.runner import EpochBasedTrainLoop
    loop = runner.train_loop  # built here; runner.train() reuses it
    if not isinstance(loop, EpochBasedTrainLoop) or 'iter' not in meta:
        return
    per_epoch = len(loop.dataloader)
    done, epochs = int(meta['iter']), int(meta.get('epoch', 0))
    twice = done - epochs * per_epoch  # steps of the unfinished epoch, run again on resume
    if twice:
        way = (f'Resume from the checkpoint of the end of epoch {epochs} (epoch_{epochs}.pth) '
               'or start again' if epochs else 'Start again')
        raise ValueError(f'{what} was saved at step {done}, during epoch {epochs + 1} '
                         f'({per_epoch} steps per epoch): resuming would re-run that epoch '
                         f'from its first batch ({twice} steps twice). {way}')


def main(argv=None) -> int:
    """Entry point."""
    args = parse_args(argv)
    cfg = build_cfg(args)
    runner = Runner.from_cfg(cfg)
    check_start(runner, cfg, args.allow_partial_load)
    runner.train()
    close_process_group()
    return 0


if __name__ == '__main__':
    from ctrl_plugin.utils.cli import run_cli
    sys.exit(run_cli(main))
