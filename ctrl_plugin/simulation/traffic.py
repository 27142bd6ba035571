"""Traffic rules of the synthetic world: car following and vehicle overlap checks.

Pure functions (numpy). Positions are **progress** along a lane (metres, increasing in the
direction of travel) or world BEV boxes ``(x, y, z, l, w, h, yaw)`` with z 0.
"""
from typing import Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from ..geometry import bev_iou

#: car following: bumper-to-bumper gap kept at standstill (m), time gap (s), largest
#: acceleration (m/s²); braking is not bounded (the gap rule brakes smoothly)
FOLLOW_MIN_GAP, FOLLOW_TIME_GAP, FOLLOW_MAX_ACCEL = 2.0, 1.2, 2.5
#: fast traffic: (min, max) lane speeds, m/s, of the overtaking and the oncoming lanes
FAST_OVERTAKING = (20.0, 40.0)
FAST_ONCOMING = (18.0, 26.0)
#: fast traffic: centre distance of the cars of the ego's lane (ahead and behind it), m —
#: more than the car-following gap at the ego's speed, so nobody brakes into the ego
FAST_PLATOON_GAP = 25.0
#: the sensor range the fast cars must pass through, m from the ego (along the road)
_SENSOR_REACH = 75.0


class Leader(NamedTuple):
    """The car ahead in a lane: ``progress`` ``(F,)`` m, ``in_lane`` ``(F,)`` bool (an
    obstacle in that frame), ``half_length`` m."""

    progress: np.ndarray
    in_lane: np.ndarray
    half_length: float


def follow_leader(start: float, v_want: np.ndarray, dt: float, lead: Optional[Leader],
                  half_length: float) -> Tuple[np.ndarray, np.ndarray]:
    """Progress and speed of a car that wants speed ``v_want`` ``(F,)`` (m/s) behind
    ``lead`` (None: a free lane).

    Its speed from frame ``i`` to ``i + 1`` is ``min(v_want[i], (gap − FOLLOW_MIN_GAP) /
    FOLLOW_TIME_GAP, v[i − 1] + FOLLOW_MAX_ACCEL · dt)``, at least 0, where ``gap`` is the
    bumper-to-bumper distance to the leader in frame ``i`` (while it is in the lane). A
    leader that never reverses is thus never closer than ``FOLLOW_MIN_GAP`` once the gap
    was larger.

    Returns:
        ``(progress (F,) m from start, speed (F,) m/s)``.
    """
    n = len(v_want)
    p = np.empty(n)
    p[0] = start
    v = np.array(v_want, dtype=np.float64)
    prev = float(v[0]) if n else 0.0
    for i in range(n - 1):
        want = float(v_want[i])
        if lead is not None and lead.in_lane[i]:
            gap = lead.progress[i] - p[i] - lead.half_length - half_length
            want = min(want, max(0.0, (gap - FOLLOW_MIN_GAP) / FOLLOW_TIME_GAP))
        v[i] = max(0.0, min(want, prev + FOLLOW_MAX_ACCEL * dt))
        prev = v[i]
        p[i + 1] = p[i] + v[i] * dt
    if n > 1:
        v[-1] = v[-2]
    return p, v


def vehicle_boxes(agents: list, frame: int) -> Tuple[np.ndarray, np.ndarray]:
    """World BEV boxes ``(K, 7)`` (z 0) of the vehicles (label 0; agents with ``label``,
    ``x``, ``y``, ``yaw`` ``(F,)``, ``size``, ``active`` ``(F,)``) active in ``frame`` and
    their agent indices ``(K,)``."""
    idx = np.array([k for k, a in enumerate(agents) if a.label == 0 and a.active[frame]],
                   np.int64)
    boxes = np.array([[agents[k].x[frame], agents[k].y[frame], 0.0, *agents[k].size,
                       agents[k].yaw[frame]] for k in idx]).reshape(-1, 7)
    return boxes, idx


def vehicle_overlaps(agents: list, frame: int, min_iou: float = 0.0
                     ) -> List[Tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j`` indices into ``agents``, of vehicles active in ``frame``
    whose BEV IoU exceeds ``min_iou``."""
    boxes, idx = vehicle_boxes(agents, frame)
    if len(idx) < 2:
        return []
    near = np.hypot(*(boxes[:, None, :2] - boxes[None, :, :2]).transpose(2, 0, 1)) < 7.0
    ii, jj = np.nonzero(np.triu(near, 1))
    if not len(ii):
        return []
    iou = bev_iou(boxes[ii], boxes[jj], aligned=True)
    return [(int(idx[a]), int(idx[b])) for a, b, q in zip(ii, jj, iou) if q > min_iou]


def end_overlaps(agents: list, preferred: set) -> int:
    """From the first frame where two vehicles overlap (BEV IoU > 0), one of them leaves the
    scene (``active`` False from that frame on): one whose ``track_id`` is in ``preferred``
    (the turning cars), else the later of the two in ``agents``. Changes ``agents`` in place;
    returns how many vehicles left."""
    cars = [a for a in agents if a.label == 0]
    removed = 0
    num_frames = len(cars[0].active) if cars else 0
    for f in range(num_frames):
        while True:
            hits = vehicle_overlaps(cars, f, min_iou=0.0)
            if not hits:
                break
            i, j = hits[0]
            pick = [k for k in (i, j) if cars[k].track_id in preferred]
            k = pick[-1] if pick else j
            cars[k].active = cars[k].active.copy()
            cars[k].active[f:] = False
            removed += 1
    return removed


class FastLanes(NamedTuple):
    """Plan of the fast-traffic lanes (road offsets ``d`` −1.75 the ego's, −5.25 overtaking,
    +1.75 / +5.25 oncoming): ``speed`` ``{d: m/s}`` and ``spawn`` ``{d: (s_lo, s_hi)}``, the
    arc-length range of the cars' start positions (the ego's lane is placed by its platoon
    rule, ``(s, s)``)."""

    speed: Dict[float, float]
    spawn: Dict[float, Tuple[float, float]]


def fast_lane_plan(rng: np.random.Generator, ego_start: float, ego_end: float, cruise: float,
                   duration: float, slots: int) -> FastLanes:
    """Speeds and start ranges of the fast lanes so that every lane's cars pass through the
    sensor range (±75 m of the ego) during the whole log: the overtaking lane from behind, as
    far as it closes in over ``duration`` s; the oncoming lanes from ahead, as far as they
    travel. Every one of a lane's ``slots`` spans at least the car-following distance at its
    speed plus a car length. ``ego_start`` / ``ego_end``: the ego's arc length (m) at the first
    / last frame; ``cruise``: its speed, m/s."""
    speed = {-1.75: cruise, -5.25: rng.uniform(*FAST_OVERTAKING),
             1.75: rng.uniform(*FAST_ONCOMING), 5.25: rng.uniform(*FAST_ONCOMING)}
    reach = _SENSOR_REACH
    spawn = {-1.75: (ego_start, ego_start),
             -5.25: (ego_start - (speed[-5.25] - cruise) * duration - reach, ego_start + reach),
             1.75: (ego_start - reach, ego_end + speed[1.75] * duration + reach),
             5.25: (ego_start - reach, ego_end + speed[5.25] * duration + reach)}
    for d, (lo, hi) in spawn.items():
        if d != -1.75:
            need = FOLLOW_MIN_GAP + FOLLOW_TIME_GAP * speed[d] + 6.0
            spawn[d] = (lo, max(hi, lo + slots * need))
    return FastLanes(speed, spawn)
