"""The mmengine side of the tools and the auto-labeller: loading a config the way the mmdet3d
tools do, distributed start-up on CPU and CUDA, dataset retargeting, hook removal, the test
loop (shared by ``tools/train.py``, ``tools/test.py`` and the auto-labeller)."""
import argparse
import os
import os.path as osp
from typing import List, Optional

from mmengine.config import Config, DictAction


def read_config(path: str, cfg_options: Optional[dict] = None) -> Config:
    """``Config.fromfile(path)`` with ``cfg_options`` merged (an epoch scheduler that ended at
    the config's ``max_epochs`` follows a changed ``train_cfg.max_epochs``). Top-level keys
    nothing reads (a misspelt ``randomnes``) are warned about
    (:func:`~ctrl_plugin.utils.config_keys.warn_unknown_keys`)."""
    from ..utils.config_keys import warn_unknown_keys
    cfg = Config.fromfile(path)
    warn_unknown_keys(path, cfg_options or ())
    if cfg_options:
        before = _max_epochs(cfg)
        cfg.merge_from_dict(cfg_options)
        after = _max_epochs(cfg)
        if (before is not None and after is not None and after != before
                and not any(k.startswith('param_scheduler') for k in cfg_options)):
            follow_max_epochs(cfg, before, after)
    return cfg


def load_config(path: str, *, work_dir: Optional[str] = None,
                cfg_options: Optional[dict] = None, launcher: str = 'none') -> Config:
    """:func:`read_config` with the launcher set and the work dir resolved (``work_dir``, else
    the config's, else ``./work_dirs/<config name>``), as the runner needs it."""
    cfg = read_config(path, cfg_options)
    cfg.launcher = launcher
    if work_dir is not None:
        cfg.work_dir = work_dir
    elif cfg.get('work_dir', None) is None:
        cfg.work_dir = osp.join('./work_dirs', osp.splitext(osp.basename(path))[0])
    if launcher != 'none':
        cpu_distributed(cfg)
    return cfg


def dist_backend() -> str:
    """``'nccl'`` where CUDA is available, else ``'gloo'`` (torch.distributed on CPU)."""
    import torch
    return 'nccl' if torch.cuda.is_available() else 'gloo'


def init_distributed(launcher: str) -> None:
    """Start torch.distributed for ``launcher`` (``'none'``: nothing; already started:
    nothing). With CUDA, mmengine's ``init_dist`` (nccl). Without, the ``pytorch`` launcher
    (``torchrun``) starts a gloo process group from torchrun's environment variables directly:
    mmengine's ``init_dist`` calls ``torch.cuda.set_device``, which a CPU build of torch
    refuses. Other launchers without CUDA go to ``init_dist`` with gloo."""
    from mmengine.dist import init_dist, is_distributed
    if launcher == 'none' or is_distributed():
        return
    if dist_backend() == 'nccl' or launcher != 'pytorch':
        init_dist(launcher, backend=dist_backend())
        return
    import torch.distributed as dist
    dist.init_process_group(backend='gloo')


def cpu_distributed(cfg: Config) -> None:
    """Without CUDA, make a distributed run of ``cfg`` work on CPU processes: the process
    group is started here (:func:`init_distributed`; the Runner then finds it started), the
    ``gloo`` backend instead of ``nccl``, and DDP without ``device_ids`` (mmengine passes the
    local rank as a CUDA device id, which DDP refuses for a CPU model). A config that names
    its own ``model_wrapper_cfg`` keeps it. No change where CUDA is available."""
    if dist_backend() == 'nccl':
        return
    init_distributed(cfg.launcher)
    env = cfg.get('env_cfg') or {}
    env.setdefault('dist_cfg', {})
    env['dist_cfg']['backend'] = 'gloo'
    cfg.env_cfg = env
    if cfg.get('model_wrapper_cfg') is None:
        cfg.model_wrapper_cfg = dict(type='MMDistributedDataParallel', device_ids=None)


def _max_epochs(cfg: Config) -> Optional[int]:
    train_cfg = cfg.get('train_cfg') or {}
    return train_cfg.get('max_epochs')


def follow_max_epochs(cfg: Config, before: int, after: int) -> List[int]:
    """Stretch the epoch-based schedulers that ended at the old ``max_epochs`` to the new one
    (a ``--cfg-options train_cfg.max_epochs=N`` would otherwise leave e.g. the one-cycle lr at
    its floor for the extra epochs); returns the indices of the schedulers changed. A
    command line that also sets ``param_scheduler`` keeps its own schedule."""
    from mmengine.logging import print_log
    scheds = cfg.get('param_scheduler') or []
    scheds = [scheds] if isinstance(scheds, dict) else list(scheds)
    changed = []
    for i, sched in enumerate(scheds):
        if sched.get('by_epoch', True) and sched.get('end') == before:
            sched['end'] = after
            changed.append(i)
    if changed:
        print_log(f'train_cfg.max_epochs {before} -> {after}: param_scheduler {changed} now '
                  f'end at epoch {after}', logger='current')
    return changed


def parse_runner_args(parser: argparse.ArgumentParser,
                      argv: Optional[List[str]] = None) -> argparse.Namespace:
    """Add the options every mmdet3d runner tool shares (``--cfg-options``, ``--launcher``,
    ``--local-rank``), parse ``argv`` and export ``LOCAL_RANK`` when the launcher did not."""
    parser.add_argument('--cfg-options', nargs='+', action=DictAction,
                        help='override settings, key=value')
    parser.add_argument('--launcher', choices=['none', 'pytorch', 'slurm', 'mpi'],
                        default='none', help='job launcher')
    parser.add_argument('--local_rank', '--local-rank', type=int, default=0)
    args = parser.parse_args(argv)
    if 'LOCAL_RANK' not in os.environ:
        os.environ['LOCAL_RANK'] = str(args.local_rank)
    return args


def enable_tta(cfg: Config) -> None:
    """Switch ``cfg`` to test-time augmentation, as mmdet3d's ``tools/test.py --tta``:
    ``cfg.tta_model`` wraps ``cfg.model``, ``cfg.tta_pipeline`` is the test pipeline and
    ``cfg.tta_collate_fn`` (when set) the test collate function."""
    missing = [k for k in ('tta_model', 'tta_pipeline') if k not in cfg]
    if missing:
        raise SystemExit(f'--tta: the config has no {" or ".join(missing)} (see '
                         'configs/_base_/track_refiner.py)')
    cfg.test_dataloader.dataset.pipeline = cfg.tta_pipeline
    if cfg.get('tta_collate_fn') is not None:
        cfg.test_dataloader.collate_fn = cfg.tta_collate_fn
    cfg.tta_model.module = cfg.model
    cfg.model = cfg.tta_model


#: config keys of training and validation, dropped when only the test loop runs
TRAIN_VAL_KEYS = ('train_dataloader', 'train_cfg', 'optim_wrapper', 'param_scheduler',
                  'val_dataloader', 'val_cfg', 'val_evaluator')


def retarget_dataset(dataset: dict, **fields) -> dict:
    """A copy of a dataloader's ``dataset`` config pointed elsewhere: ``fields`` merged in
    (e.g. ``type='SequenceFrameDataset', data_root=...``) and the config's own ``ann_file`` /
    ``data_prefix`` dropped unless ``fields`` sets them (they name the old data)."""
    out = dict(dataset)
    for key in ('ann_file', 'data_prefix'):
        if key not in fields:
            out.pop(key, None)
    out.update(fields)
    return out


def without_hooks(cfg: Config, *types: str) -> None:
    """Remove the ``custom_hooks`` of the given types from ``cfg`` (e.g. a detector config's
    ``BidirectionalTrackingHook`` when the caller tracks, or scores a subset of frames)."""
    cfg.custom_hooks = [h for h in cfg.get('custom_hooks') or [] if h.get('type') not in types]


def run_test_loop(cfg: Config, checkpoint: str) -> dict:
    """mmengine's test loop of ``cfg`` with ``checkpoint`` loaded strictly; the training and
    validation settings are dropped first (a config's training data need not exist)."""
    from mmengine.runner import Runner
    for key in TRAIN_VAL_KEYS:
        cfg[key] = None
    cfg.load_from = None
    runner = Runner.from_cfg(cfg)
    runner.load_checkpoint(checkpoint, strict=True)
    return runner.test()


def close_process_group() -> None:
    """End a distributed run on every rank together: a barrier, then the process group is
    destroyed (PyTorch asks for this at the end of a run; without it a rank that reaches
    interpreter exit first tears down its gloo / NCCL threads while the other ranks may still
    be talking to it). Does nothing outside a distributed run."""
    import torch.distributed as dist
    if dist.is_available() and dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()
