"""The compatibility fixes of ctrl_plugin.compat: each test fails without its fix."""
import subprocess
import sys
import textwrap

import pytest
import torch
from mmengine.model import BaseModel

from ctrl_plugin import compat

SPCONV_STEP = textwrap.dedent('''
    import torch, spconv.pytorch as spconv
    torch.manual_seed(0)
    coords = torch.unique(torch.randint(0, 16, (200, 3)), dim=0)
    indices = torch.cat([torch.zeros(len(coords), 1, dtype=torch.long), coords], 1).int()
    feats = torch.randn(len(coords), 4, requires_grad=True)
    x = spconv.SparseConvTensor(feats, indices, [16, 16, 16], batch_size=1)
    net = spconv.SparseSequential(spconv.SubMConv3d(4, 8, 3, indice_key='s1'),
                                  spconv.SparseConv3d(8, 8, 3, stride=2))
    out = net(x)
    out.features.sum().backward()
    assert feats.grad is not None and net[0].weight.grad.abs().sum() > 0
    print('BACKWARD_OK', out.features.shape[0])
''')


def test_fixes_applied_on_import():
    assert compat.APPLIED == {'spconv_cpu_stream': True, 'mmengine_checkpoints': True}
    assert compat.apply_all() == compat.APPLIED  # idempotent


@pytest.mark.skipif(torch.cuda.is_available(), reason='the bug only shows without CUDA')
def test_spconv_cpu_backward_needs_the_fix():
    plain = subprocess.run([sys.executable, '-c', SPCONV_STEP], capture_output=True, text=True)
    assert plain.returncode != 0 and 'BACKWARD_OK' not in plain.stdout
    assert 'cuda' in (plain.stderr or '').lower() or 'nvidia' in (plain.stderr or '').lower()
    fixed = subprocess.run([sys.executable, '-c', 'import ctrl_plugin\n' + SPCONV_STEP],
                           capture_output=True, text=True)
    assert fixed.returncode == 0, fixed.stderr[-2000:]
    assert 'BACKWARD_OK' in fixed.stdout


def test_spconv_forward_backward_in_process():
    namespace = {}
    exec(SPCONV_STEP, namespace)  # raises on failure


class _ToyModel(BaseModel):
    def __init__(self):
        super().__init__()
        self.linear = torch.nn.Linear(2, 1)

    def forward(self, inputs, labels=None, mode='tensor'):
        out = self.linear(inputs)  # default_collate stacks: inputs (B, 2), labels (B,)
        if mode == 'loss':
            return dict(loss=((out.squeeze(1) - labels) ** 2).mean())
        return out


def _runner(work_dir, max_epochs, resume=False):
    from mmengine.runner import Runner
    data = [dict(inputs=torch.tensor([float(i), 1.0]), labels=torch.tensor(float(i)))
            for i in range(8)]
    return Runner(model=_ToyModel(), work_dir=str(work_dir),
                  train_dataloader=dict(dataset=data, batch_size=4,
                                        sampler=dict(type='DefaultSampler', shuffle=False),
                                        collate_fn=dict(type='default_collate')),
                  optim_wrapper=dict(optimizer=dict(type='SGD', lr=0.01)),
                  train_cfg=dict(by_epoch=True, max_epochs=max_epochs),
                  default_hooks=dict(checkpoint=dict(type='CheckpointHook', interval=1),
                                     logger=dict(type='LoggerHook', interval=1)),
                  resume=resume, default_scope='mmengine')


def test_runner_checkpoint_resume(tmp_path):
    first = _runner(tmp_path, max_epochs=1)
    first.train()
    weight = first.model.linear.weight.detach().clone()
    ckpt = tmp_path / 'epoch_1.pth'
    assert ckpt.is_file()
    second = _runner(tmp_path, max_epochs=2, resume=True)
    second.train()
    assert second.train_loop.epoch == 2 and second.iter == 4
    assert (tmp_path / 'epoch_2.pth').is_file()
    # it resumed from epoch 1's weights (not from a fresh initialisation)
    resumed = torch.load(ckpt, weights_only=False)['state_dict']['linear.weight']
    assert torch.allclose(resumed, weight)


def test_mmengine_load_needs_the_fix(tmp_path):
    first = _runner(tmp_path, max_epochs=1)
    first.train()
    code = ('from mmengine.runner.checkpoint import _load_checkpoint\n'
            f'_load_checkpoint({str(tmp_path / "epoch_1.pth")!r}, map_location="cpu")')
    plain = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert plain.returncode != 0 and 'weights_only' in plain.stderr.replace('\n', ' ')
    fixed = subprocess.run([sys.executable, '-c', 'import ctrl_plugin\n' + code],
                           capture_output=True, text=True)
    assert fixed.returncode == 0, fixed.stderr[-2000:]


def test_plain_torch_load_stays_safe_after_the_fix(tmp_path):
    """The fix only widens mmengine's local loader (load_from / --resume): in a process that
    imported ctrl_plugin, torch.load with its default still refuses an unsafe pickle, and
    no global such as getattr was allow-listed for the whole process."""
    code = textwrap.dedent(f'''
        import os, torch, ctrl_plugin
        from ctrl_plugin import compat
        assert compat.APPLIED['mmengine_checkpoints']
        path = {str(tmp_path / 'unsafe.pth')!r}
        torch.save({{'fn': os.getcwd}}, path)
        assert getattr not in torch.serialization.get_safe_globals()
        try:
            torch.load(path)
        except Exception as err:
            assert 'weights_only' in str(err) or 'Unsupported global' in str(err), err
        else:
            raise SystemExit('torch.load accepted an unsafe pickle')
        from mmengine.runner.checkpoint import _load_checkpoint
        assert _load_checkpoint(path, map_location='cpu')['fn'] is os.getcwd
        print('SAFE_OK')
    ''')
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert run.returncode == 0 and 'SAFE_OK' in run.stdout, run.stderr[-2000:]
