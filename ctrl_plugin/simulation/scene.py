"""The pieces of a synthetic scenario: its knobs (:class:`WorldConfig`), GT agents, static
clutter and the road (:class:`Road`: arc length ``s`` and lateral offset ``d`` ↔ world
``x, y``). World frame, metres, radians, z up; see :mod:`.world` for the layout of the road.
"""
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from . import shapes

#: a turning car leaves the scene at this distance of its centre from the road centre (m)
TURN_EXIT_OFFSET = 7.0
#: fraction of the GT box (l and w, h) that an agent's mesh fills
MESH_FILL = (0.94, 0.97)
# (mean, std) of l, w, h per class, metres (Waymo-like)
SIZE_PRIORS = {0: ((4.5, 0.5), (1.9, 0.12), (1.6, 0.15)),
               1: ((0.8, 0.1), (0.8, 0.1), (1.75, 0.1)),
               2: ((1.8, 0.15), (0.7, 0.08), (1.7, 0.1))}


@dataclass
class WorldConfig:
    """Knobs of a scenario (defaults: a 20 s urban log).

    Attributes:
        num_frames: frames at ``1 / dt`` Hz.
        dt: seconds between frames.
        ego_speed: (min, max) cruise speed, m/s; ``stop_prob`` chance of one 3–6 s stop.
        max_curvature: largest road curvature, 1/m.
        num_moving_cars, num_parked_cars, num_pedestrians, num_cyclists: agents.
        short_lived_fraction: share of agents that exist for only 10–40 frames.
        turning_fraction: share of moving cars that turn off the road.
        num_poles, num_walls, num_blobs: static clutter objects.
        clutter_reflectivity: ``(lo, hi)``: each clutter object draws its reflectivity from
            ``U(lo, hi)`` (a stream of its own, so the scenario is otherwise unchanged),
            overlapping the agents' ``U(0.3, 0.9)`` so that intensity alone is no objectness
            cue; ``None``: one constant per kind (pole 0.6, wall 0.25, vegetation 0.15; the
            ``bench_v1`` world, where intensity alone told clutter from agents).
        num_fast_crossers: cyclists that cross the road at right angles at 8–13 m/s
            (0.8–1.3 m per frame, more than their 0.7 m width) — the fast-relative-motion case
            of the tracker; drawn from a stream of their own after everything else,
            so a world with them is the same world plus the crossers. They stay on for a
            single crossing (kerb to kerb plus 10 m each side).
        car_following: vehicles keep their distance (the world of the v3 bench). A car
            brakes behind a slower or stopped car of its lane (speed bounded by the gap:
            ``(gap − FOLLOW_MIN_GAP) / FOLLOW_TIME_GAP``, acceleration by ``FOLLOW_MAX_ACCEL``),
            parked cars of one side are spaced apart, turning cars turn right (to their own
            side) and leave the scene once their centre is ``TURN_EXIT_OFFSET`` m off the
            road centre, and a vehicle that would still overlap another (BEV) leaves the
            scene from that frame on (:func:`.traffic.end_overlaps`). Off: cars of one lane
            may drive through each other (the worlds of the v1 / v2 bench).
        fast_traffic: the car lanes carry fast traffic (the tracker's real-speed case,
            preset ``bench_fast``): the second lane of the ego's direction (d = −5.25) flows
            at ``FAST_OVERTAKING`` m/s and overtakes the ego, the oncoming lanes at
            ``FAST_ONCOMING`` m/s (closing on the ego at up to 40 m/s), the ego's own lane
            at the ego's cruise speed (a platoon the ego is part of, ``FAST_PLATOON_GAP``
            apart); no moving car stops.
            Cars are spread along the road so that fast ones keep entering the sensor range
            for the whole log (the road is lengthened accordingly). Off: urban lane speeds.
    """

    num_frames: int = 200
    dt: float = 0.1
    ego_speed: Tuple[float, float] = (7.0, 12.0)
    stop_prob: float = 0.4
    max_curvature: float = 1.0 / 80.0
    num_moving_cars: int = 28
    num_parked_cars: int = 24
    num_pedestrians: int = 26
    num_cyclists: int = 8
    short_lived_fraction: float = 0.15
    turning_fraction: float = 0.15
    num_poles: int = 40
    num_walls: int = 14
    num_blobs: int = 30
    clutter_reflectivity: Optional[Tuple[float, float]] = (0.1, 0.9)
    num_fast_crossers: int = 0
    car_following: bool = False
    fast_traffic: bool = False


@dataclass
class Agent:
    """A GT object: ``label`` (0 Car, 1 Pedestrian, 2 Cyclist), size ``(l, w, h)`` and, per
    frame, world pose ``x, y, yaw`` (``(F,)`` each) and ``active`` (exists in that frame)."""

    track_id: str
    label: int
    size: Tuple[float, float, float]
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    active: np.ndarray
    mesh: shapes.Mesh = None
    reflectivity: float = 0.5


@dataclass
class StaticObject:
    """Clutter (no GT): a mesh at world pose ``(x, y, yaw)`` on the ground."""

    kind: str
    x: float
    y: float
    yaw: float
    mesh: shapes.Mesh
    reflectivity: float = 0.3


class Road:
    """A curved road sampled every 0.5 m of arc length from ``s_min`` to ``s_max``."""

    def __init__(self, rng: np.random.Generator, s_min: float, s_max: float,
                 max_curvature: float) -> None:
        self.s = np.arange(s_min, s_max + 0.5, 0.5)
        knots = np.arange(s_min, s_max + 60.0, 60.0)
        kappa_k = rng.uniform(-max_curvature, max_curvature, len(knots))
        kappa_k[rng.random(len(knots)) < 0.5] = 0.0  # straight stretches
        kappa = np.interp(self.s, knots, kappa_k)
        heading = np.concatenate([[0.0], np.cumsum(kappa[:-1] * 0.5)])
        heading -= np.interp(0.0, self.s, heading)  # heading 0 at s = 0
        x = np.concatenate([[0.0], np.cumsum(np.cos(heading[:-1]) * 0.5)])
        y = np.concatenate([[0.0], np.cumsum(np.sin(heading[:-1]) * 0.5)])
        self.x = x - np.interp(0.0, self.s, x)
        self.y = y - np.interp(0.0, self.s, y)
        self.heading = heading

    def point(self, s, d) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World ``x, y`` and road heading at arc length ``s`` and lateral offset ``d``."""
        s = np.clip(s, self.s[0], self.s[-1])
        h = np.interp(s, self.s, self.heading)
        x = np.interp(s, self.s, self.x) - np.sin(h) * d
        y = np.interp(s, self.s, self.y) + np.cos(h) * d
        return x, y, h

    def frame_of(self, x: np.ndarray, y: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Arc length ``s`` and lateral offset ``d`` of world points ``(F,)`` (the inverse of
        :meth:`point`, from the nearest road sample)."""
        dist = np.hypot(x[:, None] - self.x[None], y[:, None] - self.y[None])
        k = np.argmin(dist, axis=1)
        h = self.heading[k]
        dx, dy = x - self.x[k], y - self.y[k]
        return self.s[k] + np.cos(h) * dx + np.sin(h) * dy, -np.sin(h) * dx + np.cos(h) * dy
