"""Box errors that come from what the sensor sees (the simulated detector v3).

A real learned detector errs slowly along a track: it fits its box to the visible part of
the object, so the centre is pulled towards the visible surfaces (for a vehicle mostly along
its heading: a car seen from behind is placed too near), the size follows the visible extent
and carries a per-object bias, and the rest of the error drifts slowly rather than changing
every frame. Its score says less about the box's quality than the true IoU would. This
module models that per GT track; the statistics it is calibrated to are those of
:mod:`ctrl_plugin.evaluation.functional.detector_errors` (``benchmarks/
bench_detector_realism.py`` prints them beside a real detector's).

Frames and units: boxes are mmdet3d LiDAR ``(x, y, z_bottom, l, w, h, yaw)`` in the frame's
ego frame (metres, radians); "box frame" is the GT box's frame (x along its heading, y to its
left, origin at its BEV centre). Error of a box, in the box frame::

    centre = pull · centroid(visible points) + per-track bias + AR(1) drift + white
    size   = gt · (1 + per-track bias + extent_gain · (visible extent − extent_ref)
                  + AR(1) drift + white)
    yaw    = gt + per-track bias + AR(1) drift + white (+ π with flip_prob)

The white parts shrink with the box's points (``/ √(1 + n / n_ref)``); the AR(1) parts evolve
every frame, seen or not, with coefficient ``rho`` per frame.
"""
import math
from dataclasses import dataclass
from typing import NamedTuple, Optional, Tuple

import numpy as np

from ..geometry import wrap_yaw


@dataclass
class VisibilityErrorModel:
    """v3 error model of one class (all standard deviations; see module docstring). The
    defaults are the vehicle model of preset ``waymo_offline_v3``.

    Attributes:
        pull: gain on the centroid of the visible points in the box frame ``(long, lat)``
            (dimensionless: a centroid 2 m behind the centre with gain 0.05 moves the box
            0.1 m back).
        extent_gain: gain on the visible extent ``(l, w)`` (extent of the visible points
            along the box axes / the GT size, 0…1) minus ``extent_ref``, relative size.
        extent_ref: visible extent at which the extent term is zero.
        bias_centre: per-track centre offset ``(long, lat)``, m.
        drift_centre: AR(1) centre drift ``(long, lat)``, m (stationary std).
        white_centre: per-frame centre noise ``(long, lat)`` at 0 points, m.
        rho: AR(1) coefficient per frame of every drift.
        n_ref: points at which the white noise falls to 1/√2.
        bias_z, drift_z, white_z: centre-height errors, m.
        bias_size, drift_size, white_size: relative size errors ``(l, w, h)``.
        bias_yaw, drift_yaw, white_yaw: heading errors, rad.
        flip_prob: per-frame probability of a heading turned by π.
        score_weight: share (0…1) of the score's latent quality that is the box's accuracy
            ``exp(−(centre error / score_scale)²)``; the rest is a per-track latent
            ``Beta(score_beta)`` (how confident the detector is about that object).
        score_scale: centre error (m) at which the accuracy quality is ``e⁻¹``.
        score_beta: Beta parameters of the per-track latent quality.
    """

    pull: Tuple[float, float] = (0.06, 0.03)
    extent_gain: Tuple[float, float] = (0.06, 0.04)
    extent_ref: float = 0.7
    bias_centre: Tuple[float, float] = (0.05, 0.03)
    drift_centre: Tuple[float, float] = (0.09, 0.04)
    white_centre: Tuple[float, float] = (0.17, 0.08)
    rho: float = 0.85
    n_ref: float = 60.0
    bias_z: float = 0.03
    drift_z: float = 0.035
    white_z: float = 0.045
    bias_size: Tuple[float, float, float] = (0.05, 0.05, 0.045)
    drift_size: float = 0.01
    white_size: float = 0.01
    bias_yaw: float = 0.02
    drift_yaw: float = 0.02
    white_yaw: float = 0.06
    flip_prob: float = 0.027
    score_weight: float = 0.4
    score_scale: float = 0.25
    score_beta: Tuple[float, float] = (4.0, 2.0)


class Visibility(NamedTuple):
    """What the sensor sees of one box, in the box frame.

    Attributes:
        centroid: ``(2,)`` mean of the visible points ``(long, lat)``, m.
        extent: ``(2,)`` extent of the visible points along ``(l, w)`` / the GT size (0…1).
        count: visible points used.
    """

    centroid: np.ndarray
    extent: np.ndarray
    count: int


def box_visibility(points: np.ndarray, box: np.ndarray, min_height: float = 0.2
                   ) -> Optional[Visibility]:
    """:class:`Visibility` of ``box`` from the ``(P, ≥3)`` points inside it (ego frame),
    ignoring returns less than ``min_height`` m above its bottom (ground); None with fewer
    than 2 such points."""
    pts = np.asarray(points, np.float64).reshape(-1, np.asarray(points).shape[-1])
    pts = pts[pts[:, 2] > box[2] + min_height]
    if len(pts) < 2:
        return None
    c, s = math.cos(box[6]), math.sin(box[6])
    dx, dy = pts[:, 0] - box[0], pts[:, 1] - box[1]
    local = np.stack([c * dx + s * dy, -s * dx + c * dy], 1)
    extent = np.clip(np.ptp(local, axis=0) / np.asarray(box[3:5], np.float64), 0.0, 1.0)
    return Visibility(local.mean(axis=0), extent, len(pts))


@dataclass
class TrackErrorState:
    """Per-track state of the v3 errors: biases, drifts and the last visibility seen."""

    bias_centre: np.ndarray
    bias_z: float
    bias_size: np.ndarray
    bias_yaw: float
    quality: float
    drift_centre: np.ndarray
    drift_z: float
    drift_size: np.ndarray
    drift_yaw: float
    visibility: Optional[Visibility] = None


def new_track_state(m: VisibilityErrorModel, rng: np.random.Generator) -> TrackErrorState:
    """A new track's biases (drawn once) and drifts (drawn from their stationary law)."""
    return TrackErrorState(
        bias_centre=rng.normal(0, m.bias_centre), bias_z=float(rng.normal(0, m.bias_z)),
        bias_size=rng.normal(0, m.bias_size), bias_yaw=float(rng.normal(0, m.bias_yaw)),
        quality=float(rng.beta(*m.score_beta)),
        drift_centre=rng.normal(0, m.drift_centre), drift_z=float(rng.normal(0, m.drift_z)),
        drift_size=rng.normal(0, m.drift_size, 3), drift_yaw=float(rng.normal(0, m.drift_yaw)))


def step_track_state(st: TrackErrorState, m: VisibilityErrorModel,
                     rng: np.random.Generator) -> None:
    """One frame of the AR(1) drifts (in place)."""
    r, q = m.rho, math.sqrt(1 - m.rho ** 2)
    st.drift_centre = r * st.drift_centre + q * rng.normal(0, m.drift_centre)
    st.drift_z = r * st.drift_z + q * float(rng.normal(0, m.drift_z))
    st.drift_size = r * st.drift_size + q * rng.normal(0, m.drift_size, 3)
    st.drift_yaw = r * st.drift_yaw + q * float(rng.normal(0, m.drift_yaw))


def perturb_box(gt_box: np.ndarray, num_points: int, vis: Optional[Visibility],
                st: TrackErrorState, m: VisibilityErrorModel, rng: np.random.Generator
                ) -> np.ndarray:
    """The detected box of one GT box (ego frame); ``vis`` None: the last visibility of the
    track is used (none yet: no visibility terms)."""
    if vis is not None:
        st.visibility = vis
    vis = st.visibility
    box = np.asarray(gt_box, np.float64).copy()
    shrink = 1.0 / math.sqrt(1.0 + max(num_points, 0) / m.n_ref)
    local = st.bias_centre + st.drift_centre + rng.normal(0, m.white_centre) * shrink
    rel = st.bias_size + st.drift_size + rng.normal(0, m.white_size, 3) * shrink
    if vis is not None:
        local = local + np.asarray(m.pull) * vis.centroid
        rel[:2] += np.asarray(m.extent_gain) * (vis.extent - m.extent_ref)
    c, s = math.cos(box[6]), math.sin(box[6])
    box[0] += c * local[0] - s * local[1]
    box[1] += s * local[0] + c * local[1]
    new_h = max(box[5] * (1 + rel[2]), 0.2)
    dz = st.bias_z + st.drift_z + rng.normal(0, m.white_z) * shrink
    box[2] += dz + (box[5] - new_h) / 2  # the centre height moves by dz
    box[3:5] = np.maximum(box[3:5] * (1 + rel[:2]), 0.2)
    box[5] = new_h
    box[6] += st.bias_yaw + st.drift_yaw + rng.normal(0, m.white_yaw) * shrink
    if rng.random() < m.flip_prob:
        box[6] += math.pi
    box[6] = float(wrap_yaw(box[6]))
    return box


def latent_quality(centre_error: float, st: TrackErrorState, m: VisibilityErrorModel
                   ) -> float:
    """The score's latent quality (0…1) of a detection with BEV ``centre_error`` m."""
    accuracy = math.exp(-(centre_error / m.score_scale) ** 2)
    return m.score_weight * accuracy + (1 - m.score_weight) * st.quality
