"""Auto-labelling over two processes through torch.distributed (``torchrun``, ``--launcher
pytorch``; gloo on CPU): the sequences are sharded over the ranks, the refiner runs in
mmengine's test loop on both, the summaries count every sequence once, and the labels equal
a one-process run."""
import json
import os
import subprocess
import sys

import numpy as np

from ctrl_plugin.structures import TrackSet
from tests.apis.test_autolabel import REPO, config


def test_two_processes_label_like_one(tiny_root, smoke_checkpoint, tmp_path):  # noqa: F811
    cfg_path = tmp_path / 'autolabel_cfg.py'
    cfg_path.write_text(''.join(f'{k} = {v!r}\n' for k, v in config(smoke_checkpoint).items()))
    tool = [str(REPO / 'tools' / 'autolabel.py'), str(cfg_path), '--seq-root', str(tiny_root)]
    env = dict(os.environ, OMP_NUM_THREADS='1')
    subprocess.run([sys.executable, *tool, '--out', str(tmp_path / 'one')], check=True,
                   cwd=REPO, capture_output=True, env=env)
    two = subprocess.run([sys.executable, '-m', 'torch.distributed.run', '--standalone',
                          '--nproc_per_node', '2', *tool, '--out', str(tmp_path / 'two'),
                          '--launcher', 'pytorch'], cwd=REPO, capture_output=True, text=True,
                         env=env, timeout=600)
    assert two.returncode == 0, two.stdout[-3000:] + two.stderr[-3000:]
    assert 'rank 0/2: 1' in two.stdout and 'rank 1/2: 1' in two.stdout
    stages = json.loads((tmp_path / 'two' / 'manifest.json').read_text())['stages']
    for name in ('detect', 'track', 'trackdata', 'refine', 'postprocess', 'export'):
        assert stages[name]['run'] == 2, name  # every sequence once, gathered over ranks
    names = sorted(os.listdir(tiny_root))
    for n in names:
        a = TrackSet.load(tmp_path / 'one' / 'final' / f'{n}.npz')
        b = TrackSet.load(tmp_path / 'two' / 'final' / f'{n}.npz')
        assert [t.track_id for t in a] == [t.track_id for t in b]
        for ta, tb in zip(a, b):
            np.testing.assert_allclose(ta.boxes_world, tb.boxes_world, atol=1e-5)
            np.testing.assert_allclose(ta.scores, tb.scores, atol=1e-5)
    assert (tmp_path / 'two' / 'report.html').is_file()
    assert not list((tmp_path / 'two').glob('errors.rank*'))
