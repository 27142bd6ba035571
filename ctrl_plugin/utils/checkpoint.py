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


class StateMismatch(NamedTuple):
    """How a checkpoint's ``state_dict`` differs from a module's: ``missing`` module keys it
    lacks, ``unexpected`` keys the module lacks, ``shape`` keys present in both with other
    shapes (``'key: (ckpt shape) vs (model shape)'``)."""

    missing: tuple
    unexpected: tuple
    shape: tuple

    def __bool__(self) -> bool:
        return bool(self.missing or self.unexpected or self.shape)

    def describe(self, limit: int = 5) -> str:
        """One line per kind of difference, at most ``limit`` keys each."""
        parts = []
        for name, keys in (('missing', self.missing), ('unexpected', self.unexpected),
                           ('other shape', self.shape)):
            if keys:
                more = f' (+{len(keys) - limit} more)' if len(keys) > limit else ''
                parts.append(f'{len(keys)} {name}: {", ".join(keys[:limit])}{more}')
        return '; '.join(parts)


def check_checkpoint_file(path: str, what: str = 'checkpoint') -> None:
    """Refuse a missing, empty or truncated checkpoint before anything loads it: torch's zip
    format must open (its central directory is written last, so a cut file has none).

    Raises:
        FileNotFoundError: no file ``path`` (naming ``what``).
        ValueError: the file is not a readable torch checkpoint (naming ``what`` and why).
    """
    import os
    import zipfile
    if not os.path.isfile(path):
        raise FileNotFoundError(f'{what} {path} does not exist')
    if os.path.getsize(path) == 0:
        raise ValueError(f'{what} {path} is empty (0 bytes): a save that did not finish?')
    if not zipfile.is_zipfile(path):
        raise ValueError(f'{what} {path} is not a torch checkpoint (no zip archive: '
                         'truncated, or another kind of file)')
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
    except (zipfile.BadZipFile, OSError) as err:
        raise ValueError(f'{what} {path}: unreadable ({err})') from err
    if not any(n.endswith('/data.pkl') or n == 'data.pkl' for n in names):
        raise ValueError(f'{what} {path} is a zip archive without data.pkl: not a torch '
                         'checkpoint')


def state_mismatch(state: dict, module: nn.Module) -> StateMismatch:
    """Compare a checkpoint ``state`` (its ``state_dict``, or the dict itself; a ``module.``
    prefix of a wrapped model's keys ignored) with ``module`` (unwrapped if it has
    ``.module``)."""
    state = state.get('state_dict', state) if isinstance(state, dict) else state
    state = {k[len('module.'):] if k.startswith('module.') else k: v for k, v in state.items()}
    own = getattr(module, 'module', module).state_dict()
    missing = tuple(k for k in own if k not in state)
    unexpected = tuple(k for k in state if k not in own)
    shape = tuple(f'{k}: {tuple(state[k].shape)} vs {tuple(v.shape)}' for k, v in own.items()
                  if k in state and hasattr(state[k], 'shape')
                  and tuple(state[k].shape) != tuple(v.shape))
    return StateMismatch(missing, unexpected, shape)
