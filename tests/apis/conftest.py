"""Fixtures of the auto-labelling tests: two tiny synthetic sequences and the smoke refiner
trained one epoch."""
import os
import shutil
from pathlib import Path

import pytest

from tests.conftest import load_tool

REPO = Path(__file__).resolve().parents[2]
SMOKE = str(REPO / 'configs' / 'smoke' / 'ctrl_refiner_smoke.py')


@pytest.fixture(scope='module')
def tiny_root(tmp_path_factory):
    """Two tiny synthetic sequences (12 frames each) in one root."""
    from ctrl_plugin.simulation import generate_split
    tmp = tmp_path_factory.mktemp('autolabel_data')
    out = generate_split(str(tmp), 'tiny', num_frames=12, progress=False)
    root = tmp / 'seqs'
    root.mkdir()
    for paths in out.values():
        for p in paths:
            shutil.copytree(p, root / os.path.basename(p))
    return root


@pytest.fixture(scope='module')
def smoke_checkpoint(tmp_path_factory):
    """The smoke refiner trained one epoch on the conftest's tiny track database."""
    from tests.conftest import _track_db
    tmp = tmp_path_factory.mktemp('autolabel_ckpt')
    manifest, seq_root = _track_db(tmp, 'tdb', 5, {})
    work = tmp / 'work'
    opts = [f'train_dataloader.dataset.ann_file={manifest}',
            f'val_dataloader.dataset.ann_file={manifest}', f'val_evaluator.seq_root={seq_root}',
            'train_cfg.val_interval=5']
    assert load_tool('train').main([SMOKE, '--work-dir', str(work), '--cfg-options',
                                    *opts]) == 0
    return str(work / 'epoch_1.pth')
