"""FSDWarmupHook: tells the model the training iteration, which drives FSD's foreground
warm-up (:func:`~ctrl_plugin.models.task_modules.foreground_selection.foreground_schedule`)."""
from mmdet3d.registry import HOOKS
from mmengine.hooks import Hook


@HOOKS.register_module()
class FSDWarmupHook(Hook):
    """Before every training iteration set ``model.fsd_iteration = runner.iter`` (the model
    unwrapped from DDP), and ``None`` before validation and testing (plain thresholds)."""

    priority = 'NORMAL'

    @staticmethod
    def _model(runner):
        model = runner.model
        return getattr(model, 'module', model)

    def before_train_iter(self, runner, batch_idx: int, data_batch=None) -> None:
        """Hand the iteration to the model."""
        self._model(runner).fsd_iteration = int(runner.iter)

    def before_val_epoch(self, runner) -> None:
        """Validation uses the plain thresholds."""
        self._model(runner).fsd_iteration = None

    def before_test_epoch(self, runner) -> None:
        """Testing uses the plain thresholds."""
        self._model(runner).fsd_iteration = None
