"""Post-processing of tracks: the temporal-smoothing baseline (more stages to come)."""
from .temporal_smoothing import smooth_track, smooth_trackset

__all__ = ['smooth_track', 'smooth_trackset']
