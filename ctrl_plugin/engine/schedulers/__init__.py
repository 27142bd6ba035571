"""Parameter schedulers (mmengine ``PARAM_SCHEDULERS``)."""
from .safe_one_cycle_lr import SafeOneCycleLR

__all__ = ['SafeOneCycleLR']
