"""``SafeOneCycleLR``: mmengine's ``OneCycleLR`` that also runs when a phase has no steps.

mmengine puts the end of the warm-up phase at ``pct_start · total_steps − 1``; with exactly
``1 / pct_start`` steps in all (10 at the usual ``pct_start=0.1``: a small data set, e.g. 19
frames in batches of 2 for one epoch) that is step 0, the phase starts and ends there, and the
scheduler divides by zero while it is built. Here a phase that would end where the previous
one ends is given a length of ``1e-6`` steps (the value at that step is the phase's start
value, as for one step of a longer phase); every other schedule is exactly mmengine's.
"""
from mmdet3d.registry import PARAM_SCHEDULERS
from mmengine.optim.scheduler import OneCycleLR

_MIN_PHASE = 1e-6


@PARAM_SCHEDULERS.register_module()
class SafeOneCycleLR(OneCycleLR):
    """``OneCycleLR(optimizer, eta_max, total_steps, pct_start, anneal_strategy,
    div_factor, final_div_factor, three_phase, …)`` (mmengine's arguments and units: ``eta_max``
    the peak learning rate, steps in iterations or epochs as ``by_epoch`` says) whose phases
    never have zero length (module docstring)."""

    def _get_value(self):
        start = 0.0
        for phase in self._schedule_phases:
            if phase['end_step'] == start:
                phase['end_step'] = start + _MIN_PHASE
            start = phase['end_step']
        return super()._get_value()
