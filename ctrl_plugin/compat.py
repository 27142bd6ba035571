"""Compatibility fixes for the pinned stack, applied once when ``ctrl_plugin`` is imported.

1. **spconv 2.3.8 CPU backward.** ``spconv.pytorch.cppcore.get_current_stream`` calls
   ``torch.cuda.current_stream()`` unconditionally; the backward pass of every spconv layer
   asks for it, so training on a CPU-only machine fails ("Torch not compiled with CUDA
   enabled" / "Found no NVIDIA driver"). The patched function returns stream 0 (the value
   spconv's CPU kernels ignore) when CUDA is unavailable and defers to the original otherwise.
   Modules that imported the function by name are patched too.
2. **mmengine checkpoints on torch ≥ 2.6.** ``torch.load`` defaults to ``weights_only=True``.
   An mmengine 0.10 checkpoint pickles its message hub (``HistoryBuffer`` objects whose
   statistics methods are stored through ``getattr``, numpy arrays and scalars), so
   ``Runner.resume`` and ``load_from`` raise ``UnpicklingError``. Allow-listing ``getattr``
   would quietly void the safe mode for every ``torch.load`` in the process, so instead we
   re-register mmengine's *local-file* checkpoint loader to load with ``weights_only=False``:
   the file a user passes to ``load_from`` / ``--resume`` is trusted exactly as it was with
   torch < 2.6; every other ``torch.load`` keeps torch's safe default. The
   ``HistoryBuffer``/numpy classes are also allow-listed, which is harmless and lets plain
   ``weights_only=True`` loads of weight-only files written by mmengine tools succeed.

Both are idempotent; :data:`APPLIED` records what was done.
"""
import sys
from typing import Dict

import numpy as np
import torch

APPLIED: Dict[str, bool] = {}


def patch_spconv_cpu_stream() -> bool:
    """Make spconv's stream lookup CPU-safe; returns True when spconv is present."""
    try:
        from spconv.pytorch import cppcore
    except ImportError:
        return False
    original = cppcore.get_current_stream
    if getattr(original, '_ctrl_plugin_patched', False):
        return True

    def get_current_stream() -> int:
        if not torch.cuda.is_available():
            return 0
        return original()

    get_current_stream._ctrl_plugin_patched = True  # type: ignore[attr-defined]
    get_current_stream.__wrapped__ = original  # type: ignore[attr-defined]
    for name, module in list(sys.modules.items()):
        if name.startswith('spconv') and getattr(module, 'get_current_stream', None) is original:
            module.get_current_stream = get_current_stream
    cppcore.get_current_stream = get_current_stream
    return True


def _numpy_safe_globals() -> list:
    items = [np.ndarray, np.dtype]
    if int(np.__version__.split('.')[0]) >= 2:
        from numpy._core import multiarray
    else:
        from numpy.core import multiarray
    items += [multiarray._reconstruct, multiarray.scalar]
    dtypes = getattr(np, 'dtypes', None)
    if dtypes is not None:
        items += [getattr(dtypes, n) for n in dir(dtypes) if n.endswith('DType')]
    return items


def allow_mmengine_checkpoints() -> bool:
    """Let mmengine load its own local checkpoints on torch ≥ 2.6 (see the module doc)."""
    import os.path as osp

    from mmengine.logging import HistoryBuffer
    from mmengine.runner.checkpoint import CheckpointLoader

    add = getattr(torch.serialization, 'add_safe_globals', None)
    if add is not None:
        add([HistoryBuffer] + _numpy_safe_globals())
    current = CheckpointLoader._schemes.get('')
    if getattr(current, '_ctrl_plugin_patched', False):
        return True

    def load_from_local(filename, map_location):
        """mmengine's local loader, with the pre-2.6 ``weights_only=False`` semantics."""
        filename = osp.expanduser(filename)
        if not osp.isfile(filename):
            raise FileNotFoundError(f'{filename} can not be found.')
        return torch.load(filename, map_location=map_location, weights_only=False)

    load_from_local._ctrl_plugin_patched = True  # type: ignore[attr-defined]
    CheckpointLoader.register_scheme(prefixes='', loader=load_from_local, force=True)
    return True


def apply_all() -> Dict[str, bool]:
    """Apply every fix (idempotent) and return :data:`APPLIED`."""
    APPLIED['spconv_cpu_stream'] = patch_spconv_cpu_stream()
    APPLIED['mmengine_checkpoints'] = allow_mmengine_checkpoints()
    return APPLIED
