"""Library entry points used by the tools: config loading and auto-labelling."""
from .autolabel_records import StageSummary
from .autolabeler import AutoLabeler, AutoLabelResult
from .config import enable_tta, load_config, parse_runner_args

__all__ = ['AutoLabeler', 'AutoLabelResult', 'StageSummary', 'enable_tta', 'load_config',
           'parse_runner_args']
