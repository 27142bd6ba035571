"""tools/model_converters/swap_ema.py on a checkpoint as mmengine's EMAHook writes it: the
swapped file holds the raw weights in state_dict and loads strictly into the model (a sparse
convolution included, whose loader reads the module version), swapping twice restores the
average, and bad input is a clear error that leaves the input alone."""
from types import SimpleNamespace

import pytest
import torch
from mmcv.cnn import build_conv_layer
from mmengine.hooks import EMAHook
from mmengine.runner import load_checkpoint

from ..conftest import load_tool


def _model():
    import mmdet3d.models  # noqa: F401  (registers spconv 2's SubMConv3d with mmcv)
    return torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.BatchNorm1d(4),
                               build_conv_layer(dict(type='SubMConv3d', indice_key='a'), 4, 2, 3))


def _ema_checkpoint(path):
    """A small model after a few EMA updates, saved through EMAHook.before_save_checkpoint;
    returns (raw state_dict, averaged state_dict)."""
    torch.manual_seed(0)
    model = _model()
    hook = EMAHook(momentum=0.5)
    runner = SimpleNamespace(model=model)
    hook.before_run(runner)
    for _ in range(3):
        with torch.no_grad():
            for p in model.parameters():
                p.add_(1.0)
        hook.ema_model.update_parameters(model)
    raw = {k: v.clone() for k, v in model.state_dict().items()}
    ckpt = {'meta': {'iter': 3}, 'state_dict': model.state_dict()}
    hook.before_save_checkpoint(runner, ckpt)
    torch.save(ckpt, path)
    return raw, {k: v.clone() for k, v in ckpt['state_dict'].items()}


def test_swap_gives_the_raw_weights_and_twice_the_average(tmp_path):
    tool = load_tool('swap_ema')
    src, raw_out, back = tmp_path / 'ema.pth', tmp_path / 'raw.pth', tmp_path / 'back.pth'
    raw, avg = _ema_checkpoint(src)
    # the average lags the raw weights: the first update copies (w0 + 1), the next two at
    # momentum 0.5 give w0 + 1.5, then w0 + 2.25, while the raw weights are at w0 + 3
    w = '0.weight'
    assert torch.allclose(raw[w] - avg[w], torch.full_like(raw[w], 0.75))
    assert tool.main([str(src), str(raw_out)]) == 0
    swapped = torch.load(raw_out, weights_only=False)
    assert set(swapped['state_dict']) == set(raw)
    for k in raw:
        assert torch.equal(swapped['state_dict'][k], raw[k]), k
    assert swapped['meta'] == {'iter': 3}
    # the module versions survive: without them the sparse conv's weight would be permuted
    model = _model()
    load_checkpoint(model, str(raw_out), map_location='cpu', strict=True)
    for k, v in model.state_dict().items():
        assert torch.equal(v, raw[k]), k
    assert tool.main([str(raw_out), str(back)]) == 0
    again = torch.load(back, weights_only=False)
    for k in avg:
        assert torch.equal(again['state_dict'][k], avg[k]), k


def test_bad_input_names_the_file_and_keeps_it(tmp_path):
    tool = load_tool('swap_ema')
    plain = tmp_path / 'plain.pth'
    torch.save({'state_dict': {'w': torch.ones(2)}}, plain)
    with pytest.raises(SystemExit, match='plain.pth.*no "ema_state_dict"'):
        tool.main([str(plain), str(tmp_path / 'out.pth')])
    with pytest.raises(SystemExit, match='is the input'):
        tool.main([str(plain), str(plain)])
    assert torch.equal(torch.load(plain)['state_dict']['w'], torch.ones(2))
    assert not (tmp_path / 'out.pth').exists()
