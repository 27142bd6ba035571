"""Registered runner hooks (``HOOKS``)."""
from .fsd_warmup_hook import FSDWarmupHook
from .iteration_seed_hook import IterationSeedHook

__all__ = ['FSDWarmupHook', 'IterationSeedHook']
