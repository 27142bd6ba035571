"""The tracker's options, grouped by phase (frozen dataclasses, no registry).

:class:`AssociationOptions` — how a frame's detections are matched to the tracks;
:class:`FillingOptions` — boxes between a track's observations; :class:`ExtensionOptions` —
boxes before its first and after its last observation. The field defaults are the project's
tracker (ours, chosen on the bench val split); :data:`~.settings.PAPER_SETTINGS` names the
fields that differ in the paper's tracker. Units: metres, seconds, m/s; per-class tuples are
indexed by class label.
"""
from dataclasses import dataclass, fields, replace
from typing import Dict, Optional, Tuple, Union

import numpy as np

BirthIoU = Union[None, float, Tuple[Optional[float], ...]]


def _per_class(name: str, vals, num_classes: int) -> Tuple[float, ...]:
    vals = tuple(float(v) for v in vals)
    if len(vals) != num_classes or min(vals) < 0:
        raise ValueError(f'{name}: expected {num_classes} values >= 0 (one per class), '
                         f'got {list(vals)}')
    return vals


@dataclass(frozen=True)
class AssociationOptions:
    """Matching of one frame's detections to the tracks (see the tracker's module doc).

    Attributes:
        match_threshold: minimum affinity of a match (3D IoU; for GIoU the official code
            uses −0.5).
        match_metric: ``'iou'`` or ``'giou'``.
        score_threshold: detections below it are ignored (paper: 0, keep all).
        nms_iou: BEV NMS of each frame's detections per class, or None (paper: none).
        recent_first: (ours) tracks seen in the previous frame are matched first; tracks lost
            longer take only what those leave (a matching cascade).
        distance_round: (ours) the BEV centre-distance round after the IoU round.
        distance_gates: per class, m: the largest BEV distance of a distance match.
        max_speeds: per class, m/s: a track seen once may match within
            ``gate + max_speed · Δt``.
        gate_growth: m/s: the gate of a track with a velocity grows by this per second lost.
        distance_max_lost_s: s: tracks lost longer take no distance match.
        along_speeds: (ours) per class, m/s, or None: the fast pass — a track seen once, in
            the previous frame, may take a leftover detection up to ``gate + along_speed ·
            Δt`` along its box heading and ``gate + max_speed · Δt`` across it (vehicles
            40 m/s: highway traffic and oncoming cars in the sensor frame; pedestrians
            15 m/s: passing a moving ego in the sensor frame; cyclists: none).
        init_velocity: (ours) a track's velocity from its first two observations (otherwise
            the Kalman update with the large initial velocity variance).
        birth_iou: (ours) duplicate rule of birth: an unmatched detection whose BEV IoU with a
            same-class detection matched in this frame (or a higher-scored birth) exceeds this
            starts no track; a float, one value per class (None: never), or None (off).
    """

    match_threshold: float = 0.1
    match_metric: str = 'iou'
    score_threshold: float = 0.0
    nms_iou: Optional[float] = None
    recent_first: bool = True
    distance_round: bool = True
    distance_gates: Tuple[float, ...] = (1.5, 0.8, 1.0)
    max_speeds: Tuple[float, ...] = (10.0, 3.0, 12.0)
    gate_growth: float = 2.0
    distance_max_lost_s: float = 1.0
    along_speeds: Optional[Tuple[float, ...]] = (40.0, 15.0, 12.0)
    init_velocity: bool = True
    birth_iou: BirthIoU = (0.4, 0.0, None)

    def check(self, num_classes: int) -> 'AssociationOptions':
        """These options with per-class tuples normalised; ``ValueError`` naming the field."""
        if self.match_metric not in ('iou', 'giou'):
            raise ValueError(f"match_metric must be 'iou' or 'giou', got {self.match_metric!r}")
        birth = self.birth_iou
        if birth is not None and not np.isscalar(birth):
            if len(birth) != num_classes or any(
                    t is not None and not 0.0 <= t <= 1.0 for t in birth):
                raise ValueError(f'birth_iou: expected a float or {num_classes} values in '
                                 f'[0, 1] (one per class, None: no suppression), got {birth!r}')
            birth = tuple(birth)
        along = None if self.along_speeds is None else _per_class(
            'along_speeds', self.along_speeds, num_classes)
        return replace(self, distance_gates=_per_class('distance_gates', self.distance_gates,
                                                        num_classes),
                        max_speeds=_per_class('max_speeds', self.max_speeds, num_classes),
                        along_speeds=along, birth_iou=birth)


@dataclass(frozen=True)
class FillingOptions:
    """Boxes for the frames a track missed between two observations (source ``FILLED``).

    Attributes:
        fill_gaps: fill them at all.
        fill_mode: ``'interpolate'`` (ours, offline: on the line between the observations on
            both sides) or ``'predict'`` (the paper's: the motion model from the last one).
        max_fill_gap: longest gap filled, frames (None: any).
        fill_score_decay: score factor per frame after the observation before the gap.
    """

    fill_gaps: bool = True
    fill_mode: str = 'interpolate'
    max_fill_gap: Optional[int] = None
    fill_score_decay: float = 0.9

    def check(self, num_classes: int) -> 'FillingOptions':
        """These options, or ``ValueError`` naming the field."""
        if self.fill_mode not in ('interpolate', 'predict'):
            raise ValueError(f"fill_mode must be 'interpolate' or 'predict', got "
                             f'{self.fill_mode!r}')
        if self.max_fill_gap is not None and self.max_fill_gap < 0:
            raise ValueError(f'max_fill_gap must be >= 0 or None, got {self.max_fill_gap}')
        return self


@dataclass(frozen=True)
class ExtensionOptions:
    """Forward extension and backtracing (sources ``EXTENDED_FORWARD`` / ``_BACKWARD``).

    Attributes:
        extend_forward: extend tracks after their last observation.
        backtrace: estimate the state at the first observation backward in time and extend
            into the past.
        long_track_frames: a track spanning more frames is extended to the sequence bounds
            (paper: 100); others by ``extend_frames`` (paper: 20).
        extend_score_decay: score factor per frame away from the observation (ours 0.5, so an
            extension fades within a few frames; paper 0.9).
        min_extend_observations: observations a track needs to be extended.
    """

    extend_forward: bool = True
    backtrace: bool = True
    long_track_frames: int = 100
    extend_frames: int = 20
    extend_score_decay: float = 0.5
    min_extend_observations: int = 1

    def check(self, num_classes: int) -> 'ExtensionOptions':
        """These options, or ``ValueError`` naming the field."""
        if self.min_extend_observations < 1:
            raise ValueError('min_extend_observations must be >= 1, got '
                             f'{self.min_extend_observations}')
        return self


GROUPS = {'association': AssociationOptions, 'filling': FillingOptions,
          'extension': ExtensionOptions}
#: option name → its group
GROUP_OF: Dict[str, str] = {f.name: g for g, cls in GROUPS.items() for f in fields(cls)}


def group_options(num_classes: int, flat: dict) -> Dict[str, object]:
    """``{'association': …, 'filling': …, 'extension': …}`` from flat keyword options
    (``match_threshold=…``, ``fill_mode=…``, …); an unknown name is a ``TypeError`` naming it
    and listing the known ones."""
    unknown = sorted(set(flat) - set(GROUP_OF))
    if unknown:
        raise TypeError(f'BidirectionalImmortalTracker: unknown option(s) {unknown}; known: '
                        f'{sorted(GROUP_OF)} and num_classes, motion, min_hits')
    return {g: cls(**{k: v for k, v in flat.items() if GROUP_OF[k] == g}).check(num_classes)
            for g, cls in GROUPS.items()}


def default_value(name: str):
    """The default of one option by its flat name."""
    cls = GROUPS[GROUP_OF[name]]
    return next(f.default for f in fields(cls) if f.name == name)
