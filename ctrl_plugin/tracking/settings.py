"""Named tracker settings and the checks of the tracker's arguments (no registry).

:data:`OFFLINE_SETTINGS` are the defaults of
:class:`~.bidirectional_immortal_tracker.BidirectionalImmortalTracker`;
``BidirectionalImmortalTracker(**PAPER_SETTINGS)`` is the paper's tracker.
"""
from typing import Optional, Sequence

import numpy as np

#: the paper's / official ImmortalTracker behaviour (the project's first defaults; the README's
#: earliest pipeline tables were made with them)
PAPER_SETTINGS = dict(distance_round=False, init_velocity=False, fill_mode='predict',
                      birth_iou=None, recent_first=False, extend_score_decay=0.9,
                      along_speeds=None)
#: our additions — the defaults, chosen on the bench val split (README, "Tracker"):
#: distance round, velocity from two observations, interpolated gaps, duplicate rule of birth,
#: recent tracks first, extensions whose score halves every frame, and the fast pass for
#: objects moving fast relative to the tracker's frame (along their heading)
OFFLINE_SETTINGS = dict(distance_round=True, init_velocity=True, fill_mode='interpolate',
                        birth_iou=(0.4, 0.0, None), recent_first=True, extend_score_decay=0.5,
                        along_speeds=(40.0, 15.0, 12.0))
#: the defaults before the fast pass (urban speeds only): kept to compare against
URBAN_SETTINGS = dict(OFFLINE_SETTINGS, along_speeds=None)


def check_tracker_args(*, num_classes: int, match_metric: str, fill_mode: str,
                       distance_gates: Sequence[float], max_speeds: Sequence[float],
                       max_fill_gap: Optional[int], min_hits: int,
                       min_extend_observations: int, birth_iou,
                       along_speeds: Optional[Sequence[float]] = None) -> None:
    """Raise ``ValueError`` naming the argument when a tracker setting is invalid."""
    if match_metric not in ('iou', 'giou'):
        raise ValueError(f"match_metric must be 'iou' or 'giou', got {match_metric!r}")
    if fill_mode not in ('interpolate', 'predict'):
        raise ValueError(f"fill_mode must be 'interpolate' or 'predict', got {fill_mode!r}")
    for name, vals in (('distance_gates', distance_gates), ('max_speeds', max_speeds),
                       ('along_speeds', along_speeds)):
        if vals is None and name == 'along_speeds':
            continue
        if len(vals) != num_classes or min(vals) < 0:
            raise ValueError(f'{name}: expected {num_classes} values >= 0 (one per class), '
                             f'got {list(vals)}')
    if max_fill_gap is not None and max_fill_gap < 0:
        raise ValueError(f'max_fill_gap must be >= 0 or None, got {max_fill_gap}')
    if min_hits < 1 or min_extend_observations < 1:
        raise ValueError('min_hits and min_extend_observations must be >= 1')
    if birth_iou is not None and not np.isscalar(birth_iou):
        if len(birth_iou) != num_classes or any(
                t is not None and not 0.0 <= t <= 1.0 for t in birth_iou):
            raise ValueError(f'birth_iou: expected a float or {num_classes} values in [0, 1] '
                             f'(one per class, None: no suppression), got {birth_iou!r}')
