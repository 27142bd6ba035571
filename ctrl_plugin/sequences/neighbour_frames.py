"""Past and future frames around a key frame (the offline detector's input, CTRL §4.1; spec in
docs/design.md "FSD"). Pure numpy, no registry.

Frames: every neighbour's points are moved from its own ego frame into the **key frame's ego
frame** with ``inv(ego2world_key) · ego2world_neighbour`` (metres) and get a signed time channel
``t_neighbour − t_key`` in **seconds** (key = 0, past < 0, future > 0; not squashed — the scale is
baked into trained weights). Offsets are frame-index offsets (default ±2, ±4, ±6, ±8); offsets
that fall outside the sequence are skipped (no padding).
"""
from typing import List, NamedTuple, Sequence

import numpy as np

from ..geometry.transforms import relative_pose, transform_points

#: CTRL's offline input: 4 past and 4 future frames, every second frame (t−8 … t+8)
DEFAULT_OFFSETS = (-8, -6, -4, -2, 2, 4, 6, 8)


class NeighbourFrame(NamedTuple):
    """One neighbour of a key frame (what a loader needs to read and place it)."""

    offset: int
    lidar_path: str
    num_pts_feats: int
    timestamp: float
    ego2world: np.ndarray


def neighbour_indices(key: int, num_frames: int, offsets: Sequence[int] = DEFAULT_OFFSETS
                      ) -> List[int]:
    """Frame indices ``key + offset`` inside ``[0, num_frames)``, in the order of ``offsets``
    (0 is not a neighbour)."""
    return [key + o for o in offsets if o != 0 and 0 <= key + o < num_frames]


def to_key_frame(points: np.ndarray, ego2world: np.ndarray, key_ego2world: np.ndarray,
                 dt: float) -> np.ndarray:
    """``(N, C)`` neighbour points (x, y, z first, its ego frame) → ``(N, C + 1)`` in the key
    frame's ego frame with the time channel ``dt`` (seconds) appended."""
    moved = transform_points(points, relative_pose(ego2world, key_ego2world))
    return np.concatenate([moved, np.full((len(points), 1), dt)], axis=1).astype(np.float32)


def frame_dropout(count: int, rng: np.random.Generator, prob: float = 0.2,
                  fraction: float = 0.5) -> np.ndarray:
    """Which of ``count`` neighbours to keep (``(count,)`` bool): with probability ``prob`` a
    random ``round(fraction · count)`` of them are dropped (the rule of docs/design.md "FSD":
    p = 0.2, half of the 8 neighbours); the key frame is not among them (never dropped)."""
    keep = np.ones(count, bool)
    if count and prob > 0 and rng.random() < prob:
        keep[rng.choice(count, int(round(fraction * count)), replace=False)] = False
    return keep
