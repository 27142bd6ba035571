"""Runner extensions: hooks (``HOOKS``) and parameter schedulers (``PARAM_SCHEDULERS``)."""
from . import hooks, schedulers
from .hooks import IterationSeedHook
from .schedulers import SafeOneCycleLR

__all__ = ['hooks', 'schedulers', 'IterationSeedHook', 'SafeOneCycleLR']
