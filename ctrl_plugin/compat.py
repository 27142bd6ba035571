"""Compatibility fixes for the pinned stack, applied once when ``ctrl_plugin`` is imported.

1. **spconv 2.3.8 CPU backward.** ``spconv.pytorch.cppcore.get_current_stream`` calls
   ``torch.cuda.current_stream()`` unconditionally; the backward pass of every spconv layer
   asks for it, so training on a CPU-only machine fails ("Torch not compiled with CUDA
   enabled" / "Found no NVIDIA driver"). The patched function returns stream 0 (the value
   spconv's CPU kernels ignore) when CUDA is unavailable and defers to the original otherwise.
   Modules that imported the function by name are patched too.
2. **mmengine checkpoints on torch ≥ 2.6.** ``torch.load`` defaults to ``weights_only=True``,
   which refuses the classes an mmengine 0.10 checkpoint pickles (``HistoryBuffer`` in the
   message hub, numpy arrays, dtypes and scalars), so ``Runner.resume`` raises
   ``UnpicklingError``. We register exactly those classes with
   ``torch.serialization.add_safe_globals`` — no environment variable, and loading stays in
   the safe mode for everything else.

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
    core = getattr(np, '_core', None) or np.core
    items += [core.multiarray._reconstruct, core.multiarray.scalar]
    dtypes = getattr(np, 'dtypes', None)
    if dtypes is not None:
        items += [getattr(dtypes, n) for n in dir(dtypes) if n.endswith('DType')]
    return items


def allow_mmengine_checkpoints() -> bool:
    """Allow-list the classes mmengine checkpoints contain for ``torch.load`` safe mode."""
    add = getattr(torch.serialization, 'add_safe_globals', None)
    if add is None:  # torch < 2.4 loads everything anyway
        return False
    from mmengine.logging import HistoryBuffer
    add([HistoryBuffer] + _numpy_safe_globals())
    return True


def apply_all() -> Dict[str, bool]:
    """Apply every fix (idempotent) and return :data:`APPLIED`."""
    APPLIED['spconv_cpu_stream'] = patch_spconv_cpu_stream()
    APPLIED['mmengine_checkpoints'] = allow_mmengine_checkpoints()
    return APPLIED
