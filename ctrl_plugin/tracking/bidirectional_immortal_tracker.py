"""Bidirectional immortal tracking (CTRL §3.2 and appendix "Details of Bidirectional Tracking").

Per sequence, frame by frame (world frame, boxes ``(x, y, z_bottom, l, w, h, yaw)``):

1. **Forward immortal tracking**: every track's Kalman state is predicted to the frame (real
   time gap); per class, predicted boxes and detections (``score ≥ score_threshold``, optional
   BEV NMS) are matched by the Hungarian algorithm on 3D IoU (or GIoU), pairs below
   ``match_threshold`` rejected; with ``recent_first`` tracks seen in the previous frame are
   matched first and tracks lost longer take only what those leave (a matching cascade).
   A second round (``distance_round``) matches the tracks and detections left over by centre
   distance in BEV (Hungarian, class-specific gates): a track seen once has no velocity yet,
   so an object moving more than its own size per frame would never overlap its prediction;
   its gate grows with ``max_speed · Δt``. Tracks lost for longer than ``distance_max_lost_s``
   take part only in the IoU round. A **fast pass** (``along_speeds``) then lets a track seen
   once, in the previous frame, take a leftover detection far along its box heading (fast
   and oncoming traffic, or any object passing a moving ego in the sensor frame), never far
   to its side. With ``init_velocity`` a track's velocity is set from its first two
   observations. Matched tracks are updated; unmatched detections start tracks
   (birth after one hit) unless ``birth_iou`` marks them as a duplicate of a detection that a
   track took in this frame; unmatched tracks are **never deleted** — they keep being
   predicted.
2. **Gap filling**: the frames a track missed between two observations get boxes (source
   ``FILLED``, score ``last_score · fill_score_decay^k``, k = frames since the last
   observation); the id is kept. ``fill_mode='interpolate'`` (offline) puts them on the line
   between the observations before and after the gap (centre and size linear in time, heading
   along the shorter arc); ``'predict'`` (the paper's) is the motion model's prediction from
   the last observation. Gaps longer than ``max_fill_gap`` frames are left empty (None: any).
3. **Forward extension** (``finalize``): after its last observation a track whose span (first
   to last observation) exceeds ``long_track_frames`` is extended to the sequence end, others by
   ``extend_frames`` (``EXTENDED_FORWARD``, score ``last_score · extend_score_decay^k``).
   Only tracks with at least ``min_extend_observations`` observations are extended.
4. **Backtracing**: a second Kalman filter runs backward in time over the track's observations,
   from the last to the first, to estimate the state at the first observation; the track is
   then extended into the past with the same long/short policy (``EXTENDED_BACKWARD``).

The options are grouped by phase (:mod:`.options`: association, filling, extension); their
defaults are our settings (chosen on the bench val split, docs/results.md "Tracker");
:data:`~.settings.PAPER_SETTINGS` restores the paper's / official ImmortalTracker behaviour
(IoU round only, predicted gaps, every birth, extension scores ``0.9^k``). Phase 1 is
:class:`~.forward_tracking.ForwardTracker`, phases 2–4 :func:`~.finalize.finalize_tracks`;
this class is their registered adapter.

Predicted boxes after the last observation that were never confirmed are discarded (the
forward extension replaces them). Extensions never leave ``[0, num_frames)``. Tracks with
fewer than ``min_hits`` observations are not output at all (1: every track, the paper; 2: a
track must be confirmed by a second detection — its birth-frame box is then kept).
"""
from typing import Optional
from typing import Sequence as Seq

import numpy as np
from mmdet3d.registry import TASK_UTILS

from ..structures import FrameDetections, TrackSet
from .finalize import finalize_tracks
from .forward_tracking import ForwardTracker, FrameUpdate
from .motion_model import MotionModelConfig
from .options import GROUP_OF, AssociationOptions, ExtensionOptions, FillingOptions, group_options
from .settings import OFFLINE_SETTINGS, PAPER_SETTINGS

__all__ = ['BidirectionalImmortalTracker', 'FrameUpdate', 'track_sequence', 'OFFLINE_SETTINGS',
           'PAPER_SETTINGS']


@TASK_UTILS.register_module()
class BidirectionalImmortalTracker:
    """Immortal Kalman tracking with gap filling, forward extension and backtracing.

    Args:
        num_classes: labels ``0 … num_classes − 1`` are tracked, each class separately.
        motion: the Kalman filter's noise (:class:`~.motion_model.MotionModelConfig` fields:
            P0, Q, R).
        min_hits: observations a track needs to be output (1: every track, the paper).
        association: :class:`~.options.AssociationOptions` (or its fields as a dict).
        filling: :class:`~.options.FillingOptions` (or a dict).
        extension: :class:`~.options.ExtensionOptions` (or a dict).
        **options: any field of the three groups by its own name (``score_threshold=0.3``,
            ``fill_mode='predict'``, …; the form configs and :data:`~.settings.PAPER_SETTINGS`
            use); a name given both ways is an error, an unknown one too.

    The option values are readable as attributes (``tracker.match_threshold``).
    """

    def __init__(self, *, num_classes: int = 3, motion: Optional[dict] = None,
                 min_hits: int = 1, association=None, filling=None, extension=None,
                 **options) -> None:
        flat = dict(options)
        for group, given in (('association', association), ('filling', filling),
                             ('extension', extension)):
            if given is None:
                continue
            given = given if isinstance(given, dict) else given.__dict__
            for key, value in given.items():
                if key in flat or GROUP_OF.get(key, group) != group:
                    raise TypeError(f'BidirectionalImmortalTracker: option {key!r} given twice '
                                    f'or in the wrong group ({group})')
                flat[key] = value
        if min_hits < 1:
            raise ValueError(f'min_hits must be >= 1, got {min_hits}')
        groups = group_options(num_classes, flat)
        self.association: AssociationOptions = groups['association']
        self.filling: FillingOptions = groups['filling']
        self.extension: ExtensionOptions = groups['extension']
        self.num_classes = num_classes
        self.min_hits = int(min_hits)
        self.motion = MotionModelConfig(**(motion or {}))
        self.reset()

    def __getattr__(self, name: str):
        group = GROUP_OF.get(name)
        if group is None or group not in self.__dict__:
            raise AttributeError(name)
        return getattr(self.__dict__[group], name)

    # ------------------------------------------------------------------ public interface
    def reset(self, sequence_name: str = 'sequence') -> None:
        """Forget everything; the next :meth:`update` is frame 0 of ``sequence_name``."""
        self.sequence_name = sequence_name
        self.state = ForwardTracker(self.num_classes, self.association, self.filling,
                                    self.motion, sequence_name)

    @property
    def timestamps(self):
        """Seconds of the frames tracked so far."""
        return self.state.timestamps

    def update(self, frame_detections: FrameDetections, timestamp: float,
               ego2world: np.ndarray) -> FrameUpdate:
        """Track one frame. ``frame_detections`` are in the ego frame of ``ego2world``; the
        input is not modified. Raises ``ValueError`` (the tracker's state unchanged) on a
        timestamp not after the previous, or a pose that is not a finite rigid transform."""
        return self.state.update(frame_detections, timestamp, ego2world)

    def finalize(self, num_frames: Optional[int] = None) -> TrackSet:
        """All tracks of the sequence as a :class:`TrackSet` (world frame); ``num_frames``
        defaults to the number of updates."""
        n = len(self.state.timestamps) if num_frames is None else int(num_frames)
        return finalize_tracks(self.state, self.filling, self.extension, self.min_hits, n,
                               self.metainfo())

    def metainfo(self) -> dict:
        """The settings a TrackSet of this tracker records (JSON-ready)."""
        a, f, e = self.association, self.filling, self.extension
        birth = a.birth_iou
        return dict(
            tracker='BidirectionalImmortalTracker', fill_gaps=f.fill_gaps,
            extend_forward=e.extend_forward, backtrace=e.backtrace,
            long_track_frames=e.long_track_frames, extend_frames=e.extend_frames,
            fill_mode=f.fill_mode, max_fill_gap=f.max_fill_gap,
            distance_round=a.distance_round, recent_first=a.recent_first,
            along_speeds=None if a.along_speeds is None else [float(v) for v in a.along_speeds],
            init_velocity=a.init_velocity,
            birth_iou=None if birth is None else (
                float(birth) if np.isscalar(birth) else list(birth)),
            extend_score_decay=e.extend_score_decay,
            min_extend_observations=e.min_extend_observations, min_hits=self.min_hits)


def track_sequence(detections, timestamps: Seq[float], poses: Seq[np.ndarray],
                   tracker: Optional[BidirectionalImmortalTracker] = None,
                   sequence_name: Optional[str] = None) -> TrackSet:
    """Track a whole sequence (pure function of its inputs).

    Args:
        detections: :class:`~ctrl_plugin.structures.SequenceDetections` or a list of
            :class:`~ctrl_plugin.structures.FrameDetections`, one per frame (ego frames).
        timestamps: ``(F,)`` seconds; poses: ``(F, 4, 4)`` ego → world.
        tracker: a configured tracker (default settings otherwise); it is reset first.
        sequence_name: name of the TrackSet (default: the detections' name).
    """
    frames = getattr(detections, 'frames', detections)
    name = sequence_name or getattr(detections, 'sequence_name', 'sequence')
    if not (len(frames) == len(timestamps) == len(poses)):
        raise ValueError(f'{name}: {len(frames)} detection frames, {len(timestamps)} '
                         f'timestamps and {len(poses)} poses must be equally many')
    tracker = tracker or BidirectionalImmortalTracker()
    tracker.reset(name)
    for det, stamp, pose in zip(frames, timestamps, poses):
        tracker.update(det, stamp, pose)
    return tracker.finalize(len(frames))
