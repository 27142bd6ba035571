"""Runner extensions: hooks (``HOOKS``)."""
from . import hooks
from .hooks import IterationSeedHook

__all__ = ['hooks', 'IterationSeedHook']
