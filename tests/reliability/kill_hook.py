"""A test-only hook that SIGKILLs its own training process at a given epoch and iteration
(a power cut or an OOM kill: no handler runs, nothing is flushed). Imported by the training
subprocess of ``test_bad_input.py`` through ``custom_imports``."""
import os
import signal

from mmdet3d.registry import HOOKS
from mmengine.hooks import Hook


@HOOKS.register_module()
class KillAtIterationHook(Hook):
    """Kill the process before training iteration ``iteration`` (0-based, inside the epoch) of
    epoch ``epoch`` (0-based; ``runner.epoch``)."""

    def __init__(self, epoch: int, iteration: int) -> None:
        self.epoch, self.iteration = int(epoch), int(iteration)

    def before_train_iter(self, runner, batch_idx: int, data_batch=None) -> None:
        """SIGKILL at the configured point."""
        if runner.epoch == self.epoch and batch_idx == self.iteration:
            os.kill(os.getpid(), signal.SIGKILL)
