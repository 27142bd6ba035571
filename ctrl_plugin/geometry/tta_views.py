"""Track test-time augmentation views (paper §3.4 "Track TTA", appendix): the geometry.

Pure numpy. Shape shorthand: V = views, F = proposals (time steps) of one track, P = points.

A :class:`TTAView` transforms a whole track sample — its points and its ``(F, 7)`` LiDAR boxes
``(x, y, z_bottom, l, w, h, yaw)``, all in the track's **reference pose** (ego frame of its
first frame), metres / radians — by, in this order:

1. ``flip_x``: mirror along x (``y → −y``, ``yaw → −yaw``);
2. ``flip_y``: mirror along y (``x → −x``, ``yaw → π − yaw``);
3. ``rotation``: rotate about the reference pose's z axis by that angle (``yaw += angle``).

:func:`invert_view_boxes` undoes the three steps in reverse order (each flip is its own
inverse), exactly up to float rounding, so every view's refined boxes are mapped back to the
original reference pose before they are merged.

The views' predictions are merged by :func:`ctrl_plugin.models.tta.merge_views`;
:func:`circular_median` is the heading statistic it (and TCO's median anchor) uses.
"""
import math
from typing import List, NamedTuple, Sequence

import numpy as np

TWO_PI = 2.0 * math.pi


class TTAView(NamedTuple):
    """One augmented view of a track (see module doc); the identity is ``TTAView()``."""

    flip_x: bool = False
    flip_y: bool = False
    rotation: float = 0.0  #: radians, counter-clockwise about z

    @property
    def is_identity(self) -> bool:
        """True when the view changes nothing."""
        return not self.flip_x and not self.flip_y and self.rotation == 0.0


def double_flip_views() -> List[TTAView]:
    """The paper's default: none, flip x, flip y, both (4 views)."""
    return [TTAView(fx, fy) for fx in (False, True) for fy in (False, True)]


def rotation_views(angles: Sequence[float] = (-TWO_PI / 3, 0.0, TWO_PI / 3)) -> List[TTAView]:
    """Rotations only (appendix: ``[−2π/3, 0, +2π/3]``, 3 views)."""
    return [TTAView(rotation=float(a)) for a in angles]


def combined_views(angles: Sequence[float] = (-TWO_PI / 3, 0.0, TWO_PI / 3)) -> List[TTAView]:
    """Double flip × rotations (12 views; the appendix's "+0.1 mAP" setting)."""
    return [TTAView(v.flip_x, v.flip_y, float(a)) for v in double_flip_views() for a in angles]


def _wrap(yaw: np.ndarray) -> np.ndarray:
    return (yaw + math.pi) % TWO_PI - math.pi


def _rotate_xy(xy: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return xy @ np.array([[c, -s], [s, c]]).T


def apply_view_points(points: np.ndarray, view: TTAView) -> np.ndarray:
    """``(P, C)`` points (columns ``x, y, z, …``) seen in ``view``; a new array of the same
    dtype (only x and y change)."""
    out = np.array(points, copy=True)
    if len(out):
        xy = out[:, :2].astype(np.float64)
        if view.flip_x:
            xy[:, 1] *= -1
        if view.flip_y:
            xy[:, 0] *= -1
        if view.rotation:
            xy = _rotate_xy(xy, view.rotation)
        out[:, :2] = xy
    return out


def apply_view_boxes(boxes: np.ndarray, view: TTAView) -> np.ndarray:
    """``(F, 7)`` boxes seen in ``view`` (float64 copy; yaw wrapped to ``[−π, π)``)."""
    b = np.array(boxes, dtype=np.float64, copy=True).reshape(-1, 7)
    if view.flip_x:
        b[:, 1] *= -1
        b[:, 6] = -b[:, 6]
    if view.flip_y:
        b[:, 0] *= -1
        b[:, 6] = math.pi - b[:, 6]
    if view.rotation:
        b[:, :2] = _rotate_xy(b[:, :2], view.rotation)
        b[:, 6] += view.rotation
    b[:, 6] = _wrap(b[:, 6])
    return b


def invert_view_boxes(boxes: np.ndarray, view: TTAView) -> np.ndarray:
    """Boxes predicted in ``view`` mapped back to the original reference pose: the inverse
    of :func:`apply_view_boxes` (float64 copy)."""
    b = np.array(boxes, dtype=np.float64, copy=True).reshape(-1, 7)
    if view.rotation:
        b[:, :2] = _rotate_xy(b[:, :2], -view.rotation)
        b[:, 6] -= view.rotation
    if view.flip_y:
        b[:, 0] *= -1
        b[:, 6] = math.pi - b[:, 6]
    if view.flip_x:
        b[:, 1] *= -1
        b[:, 6] = -b[:, 6]
    b[:, 6] = _wrap(b[:, 6])
    return b


def invert_view_chain(boxes: np.ndarray, chain: Sequence[Sequence]) -> np.ndarray:
    """Undo views applied one after the other (``chain`` in the order applied, each a
    :class:`TTAView` or its tuple): inverts them in reverse order."""
    out = np.array(boxes, dtype=np.float64, copy=True).reshape(-1, 7)
    for view in reversed(list(chain)):
        out = invert_view_boxes(out, TTAView(*view))
    return out


def circular_median(angles: np.ndarray, axis: int = 0) -> np.ndarray:
    """Median of angles (radians) along ``axis``, on the circle.

    The median is the sample angle whose summed circular distance ``|wrap(θ_k − θ_v)|`` to
    all angles is smallest; where several samples tie (within 1e-9 rad, e.g. the two middle
    angles of an even count, as the linear median averages them), the circular mean of the
    tied ones. One view whose heading is flipped by π moves it at most to the next sample,
    never to the flipped side. Result wrapped to ``[−π, π)``.
    """
    a = np.moveaxis(np.asarray(angles, np.float64), axis, 0)      # (V, ...)
    diff = np.abs(_wrap(a[:, None] - a[None, :]))                  # (V, V, ...)
    cost = diff.sum(axis=1)                                        # (V, ...)
    tied = cost <= cost.min(axis=0, keepdims=True) + 1e-9
    mean = np.arctan2((np.sin(a) * tied).sum(0), (np.cos(a) * tied).sum(0))
    return _wrap(mean)
