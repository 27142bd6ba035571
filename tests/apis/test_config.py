"""load_config: command-line overrides, and schedulers that follow train_cfg.max_epochs;
close_process_group, the end of a distributed run."""
from pathlib import Path

from ctrl_plugin.apis import load_config

CONFIG = str(Path(__file__).resolve().parents[2] / 'configs' / 'synthetic'
             / 'ctrl_refiner_synthetic.py')


def test_scheduler_follows_max_epochs_override():
    cfg = load_config(CONFIG)
    assert cfg.train_cfg.max_epochs == 3 and cfg.param_scheduler[0].end == 3
    cfg = load_config(CONFIG, cfg_options={'train_cfg.max_epochs': 6})
    assert cfg.train_cfg.max_epochs == 6 and cfg.param_scheduler[0].end == 6
    assert cfg.param_scheduler[0].convert_to_iter_based


def test_explicit_scheduler_override_is_kept():
    cfg = load_config(CONFIG, cfg_options={'train_cfg.max_epochs': 6,
                                           'param_scheduler.0.end': 4})
    assert cfg.param_scheduler[0].end == 4


def test_other_overrides_leave_the_schedule():
    cfg = load_config(CONFIG, cfg_options={'train_cfg.val_interval': 9}, work_dir='/tmp/x')
    assert cfg.param_scheduler[0].end == 3 and cfg.work_dir == '/tmp/x'


def test_close_process_group_ends_a_group_and_is_a_no_op_without_one(tmp_path):
    import torch.distributed as dist

    from ctrl_plugin.apis import close_process_group
    close_process_group()                      # no group: nothing to do, no error
    assert not dist.is_initialized()
    dist.init_process_group('gloo', init_method=f'file://{tmp_path / "store"}', rank=0,
                            world_size=1)
    try:
        close_process_group()
        assert not dist.is_initialized()
    finally:
        if dist.is_initialized():
            dist.destroy_process_group()
