"""IterationSeedHook: main-process randomness keyed by the training iteration.

Before every training iteration the hook seeds Python's ``random``, NumPy's global generator
and torch (CPU and every CUDA device) from ``(seed, iteration)``; ``seed`` defaults to the
runner's ``randomness.seed``. Dropout masks and any other draw of a training step are then a
function of the iteration only. Without it a run resumed from a checkpoint differs from an
uninterrupted one: mmengine reseeds at resume, and creating fresh dataloader iterators draws
from torch's generator at other moments than in the uninterrupted run. Use it with
:class:`~ctrl_plugin.datasets.samplers.EpochSeededSampler` for the dataset side.
"""
import random
from typing import Optional

import numpy as np
import torch
from mmdet3d.registry import HOOKS
from mmengine.hooks import Hook


@HOOKS.register_module()
class IterationSeedHook(Hook):
    """Seed ``random``, NumPy and torch from ``(seed, runner.iter)`` before each training
    iteration (see module doc).

    Args:
        seed: base seed; None: the runner's ``randomness.seed`` (0 if it has none).
    """

    priority = 'VERY_HIGH'

    def __init__(self, seed: Optional[int] = None) -> None:
        self.seed = seed

    def before_train_iter(self, runner, batch_idx: int, data_batch=None) -> None:
        """Reseed every generator of this process for iteration ``runner.iter``."""
        base = self.seed if self.seed is not None else getattr(runner, 'seed', None)
        state = np.random.SeedSequence([int(base or 0), int(runner.iter)]).generate_state(2)
        random.seed(int(state[0]))
        np.random.seed(int(state[0]))
        torch.manual_seed(int(state[1]))
