"""Loading part of a checkpoint into a module (no registry).

mmengine's ``Pretrained`` initializer with a ``prefix`` strips the keys but drops the state
dict's ``_metadata``; spconv 2 modules under mmdet3d read the metadata ``version`` to tell
their own kernel layout from mmcv's and, without it, permute every sparse-conv kernel (a
"size mismatch" warning, nothing loaded). :func:`load_prefixed` keeps the metadata.
"""
from collections import OrderedDict
from typing import NamedTuple

from torch import nn


class PartialLoad(NamedTuple):
    """What :func:`load_prefixed` copied: ``loaded`` tensors, ``missing`` module keys the
    checkpoint part lacks (e.g. a refiner's own output layer)."""

    loaded: int
    missing: tuple


def load_prefixed(module: nn.Module, checkpoint: str, prefix: str) -> PartialLoad:
    """Copy the tensors of ``checkpoint`` named ``prefix…`` (e.g. ``'backbone.'`` of an FSD
    checkpoint) into ``module`` (names without the prefix). Shapes must match: a mismatch or
    a part with no tensor at all is an error naming the checkpoint."""
    from mmengine.runner.checkpoint import _load_checkpoint
    ckpt = _load_checkpoint(checkpoint, map_location='cpu')
    state = ckpt.get('state_dict', ckpt) if isinstance(ckpt, dict) else ckpt
    part = OrderedDict((k[len(prefix):], v) for k, v in state.items() if k.startswith(prefix))
    if not part:
        raise KeyError(f'{checkpoint}: no tensor named {prefix}* (checkpoint keys start with '
                       f'{sorted({k.split(".")[0] for k in state})})')
    meta = getattr(state, '_metadata', None)
    if meta is not None:
        root = prefix.rstrip('.')
        part._metadata = OrderedDict(
            ('' if k == root else k[len(prefix):], v) for k, v in meta.items()
            if k == root or k.startswith(prefix))
    result = module.load_state_dict(part, strict=False)
    if result.unexpected_keys:
        raise KeyError(f'{checkpoint}: {prefix}* holds tensors the module lacks: '
                       f'{result.unexpected_keys[:5]}')
    return PartialLoad(len(part), tuple(result.missing_keys))
