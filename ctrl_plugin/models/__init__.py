"""Models of the refiner; for now the task modules (label assignment)."""
from . import task_modules
from .task_modules import ObjectCentricAssigner, TrackCentricAssigner

__all__ = ['task_modules', 'ObjectCentricAssigner', 'TrackCentricAssigner']
