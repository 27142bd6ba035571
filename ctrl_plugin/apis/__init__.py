"""Library entry points used by the tools."""
from .config import load_config, parse_runner_args

__all__ = ['load_config', 'parse_runner_args']
