"""A training run resumed from a checkpoint equals an uninterrupted one: the
augmentation is seeded per (epoch, sample) by EpochSeededSampler + TrackDataset, the
main-process randomness per iteration by IterationSeedHook."""
from pathlib import Path

import torch
from mmdet3d.registry import DATA_SAMPLERS, DATASETS, HOOKS

from tests.conftest import load_tool

REPO = Path(__file__).resolve().parents[2]


def test_sampler_yields_epoch_and_dataset_seeds_per_sample(tiny_track_db):
    manifest, _ = tiny_track_db
    pipeline = [dict(type='TrackProposalJitter'), dict(type='PackTrackInputs')]
    ds = DATASETS.build(dict(type='TrackDataset', ann_file=str(manifest), pipeline=pipeline))
    sampler = DATA_SAMPLERS.build(dict(type='EpochSeededSampler', dataset=ds, shuffle=True,
                                       seed=0))
    sampler.set_epoch(3)
    keys = list(sampler)
    assert sorted(k[0] for k in keys) == list(range(len(ds))) and {k[1] for k in keys} == {3}
    a = ds[(0, 3)]['inputs']['proposals']
    ds[(1, 3)]  # another sample in between changes nothing
    torch.testing.assert_close(ds[(0, 3)]['inputs']['proposals'], a)
    assert not torch.equal(ds[(0, 4)]['inputs']['proposals'], a)  # another epoch: new draw
    hook = HOOKS.build(dict(type='IterationSeedHook', seed=5))
    runner = type('R', (), {'iter': 7})()
    hook.before_train_iter(runner, 0)
    x = torch.rand(3)
    hook.before_train_iter(runner, 0)
    torch.testing.assert_close(torch.rand(3), x)


def test_resumed_training_equals_uninterrupted(tiny_track_db, tmp_path, one_thread):
    manifest, seq_root = tiny_track_db
    config = str(REPO / 'configs' / 'smoke' / 'ctrl_refiner_smoke.py')
    opts = [f'train_dataloader.dataset.ann_file={manifest}',
            f'val_dataloader.dataset.ann_file={manifest}',
            f'test_dataloader.dataset.ann_file={manifest}',
            f'val_evaluator.seq_root={seq_root}', f'test_evaluator.seq_root={seq_root}',
            'train_cfg.max_epochs=2', 'train_cfg.val_interval=10',
            'model.head.dropout=0.2']  # dropout draws from torch's generator
    train = load_tool('train')
    whole, part = tmp_path / 'whole', tmp_path / 'part'
    assert train.main([config, '--work-dir', str(whole), '--cfg-options', *opts]) == 0
    # "killed" after epoch 1: a fresh process state resumes from the epoch-1 checkpoint
    part.mkdir()
    (part / 'epoch_1.pth').write_bytes((whole / 'epoch_1.pth').read_bytes())
    torch.manual_seed(123)  # whatever state the new process starts in
    assert train.main([config, '--work-dir', str(part), '--resume', str(part / 'epoch_1.pth'),
                       '--cfg-options', *opts]) == 0
    a = torch.load(whole / 'epoch_2.pth', map_location='cpu', weights_only=False)['state_dict']
    b = torch.load(part / 'epoch_2.pth', map_location='cpu', weights_only=False)['state_dict']
    assert a.keys() == b.keys()
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=key)
