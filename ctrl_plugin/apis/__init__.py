"""Library entry points of the tools: the mmengine runner helpers (:mod:`.runner`) and the
auto-labeller (:mod:`.autolabel`)."""
from .autolabel import AutoLabeler, AutoLabelResult, StageSummary
from .runner import close_process_group, enable_tta, load_config, parse_runner_args

__all__ = ['AutoLabeler', 'AutoLabelResult', 'StageSummary', 'close_process_group',
           'enable_tta', 'load_config', 'parse_runner_args']
