"""Constant-velocity Kalman motion model of 3D boxes (ImmortalTracker / AB3DMOT settings).

State ``[x, y, z, θ, l, w, h, vx, vy, vz]`` (world frame, metres, radians, m/s), measurement
``[x, y, z, θ, l, w, h]``; ``F`` is rebuilt every step with the real time gap ``dt`` (seconds,
negative for backward prediction). Defaults: ``P0 = 10 · diag(1 × 7, 1000 × 3)`` (unknown
velocity), ``Q = q · I``, ``R = r · I`` with ``q = r = 1``.

:func:`make_filter` builds the per-track filterpy ``KalmanFilter`` with these settings — the
reference. :class:`BatchedCVFilter` runs the same equations for many tracks at once in numpy
(the tracker keeps thousands of immortal tracks alive, and per-object filters would miss its
speed target); a test checks it against filterpy step by step.

Orientation: before an update, when the predicted and detected headings differ by more than
π/2 the state heading is flipped by π, then moved next to the detection so the innovation is
the small angle between them.
"""
import math
from dataclasses import dataclass

import numpy as np

DIM_X, DIM_Z = 10, 7


@dataclass
class MotionModelConfig:
    """Noise settings (see module docstring)."""

    p0_scale: float = 10.0
    p0_velocity: float = 1000.0
    q: float = 1.0
    r: float = 1.0


def transition(dt: float) -> np.ndarray:
    """``(10, 10)`` constant-velocity transition for a time gap ``dt`` (s)."""
    f = np.eye(DIM_X)
    f[0, 7] = f[1, 8] = f[2, 9] = dt
    return f


def initial_covariance(cfg: MotionModelConfig) -> np.ndarray:
    """``P0``: ``p0_scale · diag(1, …, 1, p0_velocity × 3)``."""
    p = np.eye(DIM_X)
    p[7:, 7:] *= cfg.p0_velocity
    return p * cfg.p0_scale


def make_filter(box: np.ndarray, cfg: MotionModelConfig = None):
    """filterpy ``KalmanFilter(dim_x=10, dim_z=7)`` initialised at a LiDAR box ``(7,)``
    (``(x, y, z, l, w, h, yaw)``; zero velocity)."""
    from filterpy.kalman import KalmanFilter
    cfg = cfg or MotionModelConfig()
    kf = KalmanFilter(dim_x=DIM_X, dim_z=DIM_Z)
    kf.F = transition(0.1)
    kf.H = np.eye(DIM_Z, DIM_X)
    kf.P = initial_covariance(cfg)
    kf.Q = np.eye(DIM_X) * cfg.q
    kf.R = np.eye(DIM_Z) * cfg.r
    kf.x = box_to_state(box)[:, None]
    return kf


def box_to_state(box: np.ndarray) -> np.ndarray:
    """LiDAR box(es) ``(..., 7)`` → state(s) ``(..., 10)`` (zero velocity)."""
    box = np.asarray(box, np.float64)
    out = np.zeros(box.shape[:-1] + (DIM_X,))
    out[..., :3] = box[..., :3]
    out[..., 3] = box[..., 6]
    out[..., 4:7] = box[..., 3:6]
    return out


def state_to_box(state: np.ndarray) -> np.ndarray:
    """State(s) ``(..., 10)`` → LiDAR box(es) ``(..., 7)``, yaw wrapped to ``[-π, π)``."""
    s = np.asarray(state, np.float64)
    out = np.empty(s.shape[:-1] + (7,))
    out[..., :3] = s[..., :3]
    out[..., 3:6] = np.maximum(s[..., 4:7], 1e-3)
    out[..., 6] = (s[..., 3] + math.pi) % (2 * math.pi) - math.pi
    return out


def align_heading(state_yaw: np.ndarray, det_yaw: np.ndarray) -> np.ndarray:
    """State headings flipped by π where they differ from the detection by > π/2, then moved
    within π/2 of the detection (same angle modulo 2π)."""
    diff = (det_yaw - state_yaw + math.pi) % (2 * math.pi) - math.pi
    flipped = np.where(np.abs(diff) > math.pi / 2, state_yaw + math.pi, state_yaw)
    diff = (det_yaw - flipped + math.pi) % (2 * math.pi) - math.pi
    return det_yaw - diff


class BatchedCVFilter:
    """The motion model for ``T`` tracks at once: ``x (T, 10)``, ``P (T, 10, 10)``."""

    def __init__(self, cfg: MotionModelConfig = None) -> None:
        self.cfg = cfg or MotionModelConfig()
        self._p0 = initial_covariance(self.cfg)
        self._x = np.zeros((64, DIM_X))
        self._P = np.zeros((64, DIM_X, DIM_X))
        self._n = 0

    @property
    def x(self) -> np.ndarray:
        """``(T, 10)`` states (a view into a growing buffer)."""
        return self._x[:self._n]

    @property
    def P(self) -> np.ndarray:  # noqa: N802 (the usual Kalman name)
        """``(T, 10, 10)`` covariances (a view into a growing buffer)."""
        return self._P[:self._n]

    def __len__(self) -> int:
        return self._n

    def add(self, boxes: np.ndarray) -> np.ndarray:
        """Start tracks at ``boxes (N, 7)``; returns their row indices."""
        boxes = np.asarray(boxes, np.float64).reshape(-1, 7)
        start, end = self._n, self._n + len(boxes)
        if end > len(self._x):  # grow the buffers geometrically
            cap = max(end, 2 * len(self._x))
            self._x = np.concatenate([self._x, np.zeros((cap - len(self._x), DIM_X))])
            self._P = np.concatenate([self._P, np.zeros((cap - len(self._P), DIM_X, DIM_X))])
        self._x[start:end] = box_to_state(boxes)
        self._P[start:end] = self._p0
        self._n = end
        return np.arange(start, end)

    def predict(self, dt, rows: np.ndarray = None) -> None:
        """``x ← F x``, ``P ← F P Fᵀ + Q`` for ``rows`` (default all, in place); ``dt`` is
        one gap in seconds or one per row."""
        if rows is None:
            x, p = self.x, self.P  # views: updated in place
        else:
            x, p = self.x[rows], self.P[rows]
        dt = np.broadcast_to(np.asarray(dt, np.float64), (x.shape[0],))
        x[:, :3] += dt[:, None] * x[:, 7:10]
        # F P Fᵀ with F = I + dt E (E maps velocity into position): rows, then columns
        p[:, :3, :] += dt[:, None, None] * p[:, 7:10, :]
        p[:, :, :3] += dt[:, None, None] * p[:, :, 7:10]
        diag = np.arange(DIM_X)
        p[:, diag, diag] += self.cfg.q
        if rows is not None:
            self.x[rows], self.P[rows] = x, p

    def update(self, rows: np.ndarray, boxes: np.ndarray) -> None:
        """Kalman update of ``rows`` with measured ``boxes (len(rows), 7)`` (heading aligned
        first, state heading wrapped afterwards)."""
        if len(rows) == 0:
            return
        z = box_to_state(boxes)[:, :DIM_Z]
        x, p = self.x[rows].copy(), self.P[rows]
        x[:, 3] = align_heading(x[:, 3], z[:, 3])
        # S = H P Hᵀ + R is diagonal: P0, Q and R are, and F couples each position only with
        # its own velocity, so no two measured components ever correlate; K = P Hᵀ S⁻¹ is
        # then a column scaling (the general solve cost 60 % of the tracker's update time)
        diag = np.arange(DIM_Z)
        k = p[:, :, :DIM_Z] / (p[:, diag, diag] + self.cfg.r)[:, None, :]
        y = z - x[:, :DIM_Z]
        x = x + np.einsum('tij,tj->ti', k, y)
        # P − K H P (equal to filterpy's Joseph form for the optimal gain, to rounding)
        p = p - k @ p[:, :DIM_Z, :]
        x[:, 3] = (x[:, 3] + math.pi) % (2 * math.pi) - math.pi
        self.x[rows], self.P[rows] = x, p

    def boxes(self, rows: np.ndarray = None) -> np.ndarray:
        """Current boxes ``(T, 7)`` of ``rows`` (default all)."""
        return state_to_box(self.x if rows is None else self.x[rows])


def propagate(state: np.ndarray, dts: np.ndarray) -> np.ndarray:
    """Mean states after pure prediction from ``state (10,)`` by each of ``dts (K,)``
    (seconds from the state's time): ``(K, 10)``."""
    out = np.repeat(np.asarray(state, np.float64)[None], len(dts), axis=0)
    out[:, :3] += np.asarray(dts)[:, None] * out[:, 7:10]
    return out
