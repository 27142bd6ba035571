"""Named tracker settings (flat option names of
:class:`~.bidirectional_immortal_tracker.BidirectionalImmortalTracker`; no registry).

``BidirectionalImmortalTracker(**PAPER_SETTINGS)`` is the paper's / official ImmortalTracker
behaviour; :data:`OFFLINE_SETTINGS` are the same options at the project's defaults (read off
the option dataclasses in :mod:`.options`, not repeated); :data:`URBAN_SETTINGS` are the
defaults without the fast pass, kept to compare against.
"""
from .options import default_value

#: the paper's tracker: IoU round only, velocity from the Kalman update, predicted gaps, every
#: detection may start a track, no cascade, extension scores 0.9^k, no fast pass
PAPER_SETTINGS = dict(distance_round=False, init_velocity=False, fill_mode='predict',
                      birth_iou=None, recent_first=False, extend_score_decay=0.9,
                      along_speeds=None)
#: our defaults for the same options (chosen on the bench val split)
OFFLINE_SETTINGS = {name: default_value(name) for name in PAPER_SETTINGS}
#: the defaults without the fast pass (urban speeds only)
URBAN_SETTINGS = dict(OFFLINE_SETTINGS, along_speeds=None)
