"""Summary statistics of sequences (what a person checks after a conversion)."""
from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np

from ..structures import Sequence


@dataclass
class ClassStats:
    """GT statistics of one class over a sequence.

    Attributes:
        boxes: GT boxes over all frames.
        tracks: distinct track ids.
        median_points: median LiDAR points per box (NaN without boxes).
        level2_fraction: share of boxes at LEVEL_2 (≤ 5 points).
        empty_fraction: share of boxes with 0 points (dropped by the evaluation).
    """

    boxes: int
    tracks: int
    median_points: float
    level2_fraction: float
    empty_fraction: float


@dataclass
class SequenceStats:
    """Statistics of one sequence (see :func:`sequence_statistics`)."""

    name: str
    frames: int
    duration_s: float
    mean_points_per_frame: float
    per_class: Dict[str, ClassStats] = field(default_factory=dict)


def sequence_statistics(seq: Sequence, load_points: bool = True) -> SequenceStats:
    """Frames, duration, points per frame (reads each point file if ``load_points``), and per
    class box/track counts and point statistics from the stored ``num_lidar_pts``."""
    stamps = seq.timestamps
    duration = float(stamps[-1] - stamps[0]) if len(stamps) > 1 else 0.0
    mean_pts = float('nan')
    if load_points and len(seq):
        mean_pts = float(np.mean([seq.load_points(i).shape[0] for i in range(len(seq))]))
    per_class = {}
    for c, name in enumerate(seq.classes):
        nums: List[np.ndarray] = []
        ids = set()
        for frame in seq.frames:
            if frame.gt is None:
                continue
            sel = frame.gt.labels == c
            nums.append(frame.gt.num_lidar_pts[sel])
            ids.update(frame.gt.track_ids[sel].tolist())
        num = np.concatenate(nums) if nums else np.zeros(0, np.int64)
        known = num[num >= 0]
        per_class[name] = ClassStats(
            boxes=int(num.size), tracks=len(ids),
            median_points=float(np.median(known)) if known.size else float('nan'),
            level2_fraction=float(np.mean(known <= 5)) if known.size else float('nan'),
            empty_fraction=float(np.mean(known == 0)) if known.size else float('nan'))
    return SequenceStats(seq.name, len(seq), duration, mean_pts, per_class)


def format_statistics(stats: List[SequenceStats]) -> str:
    """A plain-text table, one row per (sequence, class)."""
    head = (f'{"sequence":<18}{"frames":>7}{"dur s":>7}{"pts/frame":>11}  {"class":<11}'
            f'{"boxes":>7}{"tracks":>7}{"med pts":>9}{"L2 %":>7}{"0-pt %":>8}')
    lines = [head, '-' * len(head)]
    for s in stats:
        first = True
        for name, c in s.per_class.items():
            lead = (f'{s.name:<18}{s.frames:>7}{s.duration_s:>7.1f}{s.mean_points_per_frame:>11.0f}'
                    if first else ' ' * 43)
            lines.append(f'{lead}  {name:<11}{c.boxes:>7}{c.tracks:>7}{c.median_points:>9.1f}'
                         f'{100 * c.level2_fraction:>7.1f}{100 * c.empty_fraction:>8.1f}')
            first = False
    return '\n'.join(lines)
