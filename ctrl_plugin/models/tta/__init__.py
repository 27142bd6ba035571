"""Test-time augmentation of the refiner (``TrackTTAModel``) and the merge of its views."""
from .merge_views import MergedBoxes, merge_views
from .track_tta_model import TrackTTAModel

__all__ = ['MergedBoxes', 'merge_views', 'TrackTTAModel']
