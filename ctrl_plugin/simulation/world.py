"""Scenario of a synthetic driving log: road, ego motion, agents and static clutter.

Everything lives in the **world** frame (metres, radians, z up). Traffic is laid out in road
coordinates — arc length ``s`` along a curved road and lateral offset ``d`` (left positive) —
so agents keep to lanes, sidewalks and parking strips and their headings follow the road:

=========  ===================================================================
 d (m)      what
=========  ===================================================================
 ±1.75      car lanes (−: ego's direction, +: oncoming); ±5.25 second lanes
 ±7.6       bike lanes (cyclists)
 ±9.6       parked cars (static GT cars)
 ±11.5…13   sidewalks (pedestrians walk along them; some cross the road)
 ±14…22     poles, walls with gaps, vegetation blobs (clutter, no GT)
=========  ===================================================================

Agents move with constant velocity, with acceleration/stops, or turn off the road at a
constant turn rate; some exist only for a short interval. The ground is a plane with a slight
slope and low-frequency bumps (:meth:`World.ground_z`).
"""
import math
from typing import List, Optional, Tuple

import numpy as np

from . import shapes
from .scene import (
    MESH_FILL,
    SIZE_PRIORS,
    TURN_EXIT_OFFSET,
    Agent,
    Road,
    StaticObject,
    WorldConfig,
)
from .traffic import (
    FAST_ONCOMING,
    FAST_OVERTAKING,
    FAST_PLATOON_GAP,
    Leader,
    end_overlaps,
    fast_lane_plan,
    follow_leader,
)


class World:
    """A whole scenario built from a seed (see module docstring)."""

    def __init__(self, seed: int, cfg: WorldConfig = None) -> None:
        self.cfg = cfg or WorldConfig()
        self.rng = np.random.default_rng(seed)
        c, rng = self.cfg, self.rng
        n = c.num_frames
        self.t = np.arange(n) * c.dt
        self.ego_cruise = float(rng.uniform(*c.ego_speed))
        speed = self._speed_profile(n, self.ego_cruise, c.stop_prob)
        self.ego_s = np.concatenate([[0.0], np.cumsum(speed[:-1] * c.dt)])
        span = (self.ego_s[0] - 110.0, self.ego_s[-1] + 110.0)
        # fast traffic starts up to (fastest speed · duration) away along the road
        extra = (FAST_OVERTAKING[1] + FAST_ONCOMING[1]) * n * c.dt if c.fast_traffic else 0.0
        self.road = Road(rng, span[0] - 150.0 - extra, span[1] + 150.0 + extra,
                         c.max_curvature)
        ex, ey, eh = self.road.point(self.ego_s, -1.75)
        self.ego_xy, self.ego_yaw = np.stack([ex, ey], 1), eh
        self.span = span
        self.bumps = rng.uniform(0, 2 * math.pi, 4)
        self.slope = rng.uniform(-0.01, 0.01, 2)
        self.agents: List[Agent] = []
        self.statics: List[StaticObject] = []
        self.turning_ids = set()  # car following: the cars that turn off the road
        self.vehicles_removed = 0  # car following: vehicles that left to end an overlap
        self._make_agents()
        self._make_clutter()
        if c.clutter_reflectivity is not None:
            lo, hi = c.clutter_reflectivity
            own = np.random.default_rng([seed, 104729])
            for obj in self.statics:
                obj.reflectivity = float(own.uniform(lo, hi))
        if c.num_fast_crossers:
            self._make_fast_crossers(np.random.default_rng([seed, 15485863]))
        if c.car_following:
            self.vehicles_removed = end_overlaps(self.agents, self.turning_ids)

    # -- ground ---------------------------------------------------------------------------
    def ground_z(self, x, y):
        """Ground height (m) at world ``x, y``: slope plus two gentle sinusoids."""
        b = self.bumps
        return (self.slope[0] * x + self.slope[1] * y + 0.15 * np.sin(x / 23.0 + b[0])
                * np.cos(y / 31.0 + b[1]) + 0.05 * np.sin(x / 7.0 + b[2] + y / 11.0))

    def ego_pose(self, i: int) -> np.ndarray:
        """``(4, 4)`` ego → world pose of frame ``i`` (upright, on the ground)."""
        x, y = self.ego_xy[i]
        yaw = self.ego_yaw[i]
        pose = np.eye(4)
        pose[:2, :2] = ((math.cos(yaw), -math.sin(yaw)), (math.sin(yaw), math.cos(yaw)))
        pose[:3, 3] = (x, y, float(self.ground_z(x, y)))
        return pose

    # -- agents ---------------------------------------------------------------------------
    def _speed_profile(self, n: int, cruise: float, stop_prob: float) -> np.ndarray:
        v = np.full(n, cruise)
        if self.rng.random() < stop_prob and n > 60:
            start = int(self.rng.integers(10, n - 50))
            length = int(self.rng.integers(30, 60))
            ramp = 20
            prof = np.ones(n)
            prof[start:start + ramp] = np.linspace(1, 0, ramp)
            prof[start + ramp:start + ramp + length] = 0.0
            end = start + ramp + length
            prof[end:end + ramp] = np.linspace(0, 1, len(prof[end:end + ramp]))
            v = cruise * prof
        return v

    def _size(self, label: int, rng: Optional[np.random.Generator] = None
              ) -> Tuple[float, float, float]:
        rng = self.rng if rng is None else rng
        return tuple(float(max(0.3, rng.normal(m, s))) for m, s in SIZE_PRIORS[label])

    def _active(self) -> np.ndarray:
        n = self.cfg.num_frames
        active = np.ones(n, bool)
        if self.rng.random() < self.cfg.short_lived_fraction:
            length = int(self.rng.integers(10, 41))
            start = int(self.rng.integers(0, max(1, n - length)))
            active[:] = False
            active[start:start + length] = True
        return active

    def _road_pose(self, s: np.ndarray, d: np.ndarray, reverse: bool) -> tuple:
        """World ``x, y`` and heading (wrapped to [−π, π)) of an agent at road coordinates
        ``s, d`` ``(F,)``, facing against the road direction when ``reverse``."""
        x, y, h = self.road.point(s, d)
        ds = np.gradient(s) if len(s) > 1 else np.zeros(1)
        dd = np.gradient(d) if len(d) > 1 else np.zeros(1)
        turn = np.arctan2(dd, np.where(np.abs(ds) < 1e-6, 1e-6, np.abs(ds)))
        yaw = h + math.pi - turn if reverse else h + turn
        return x, y, (yaw + math.pi) % (2 * math.pi) - math.pi

    def _add(self, label: int, s: np.ndarray, d: np.ndarray, reverse: bool,
             size=None, active=None) -> Agent:
        size = size or self._size(label)
        x, y, yaw = self._road_pose(s, d, reverse)
        builder = {0: shapes.car, 1: shapes.pedestrian, 2: shapes.cyclist}[label]
        # the surface sits a little inside its GT box, as real labels enclose their object
        mesh = builder(size[0] * MESH_FILL[0], size[1] * MESH_FILL[0], size[2] * MESH_FILL[1])
        agent = Agent(f'{["car", "ped", "cyc"][label]}_{len(self.agents):03d}', label, size,
                      x, y, yaw, self._active() if active is None else active, mesh,
                      float(self.rng.uniform(0.3, 0.9)))
        self.agents.append(agent)
        return agent

    def _make_agents(self) -> None:
        c, rng, t = self.cfg, self.rng, self.t
        s_lo, s_hi = self.span
        lanes = [-1.75, -5.25, 1.75, 5.25]
        lane_speed = {d: rng.uniform(6.0, 14.0) for d in lanes}
        spawn = {d: (s_lo, s_hi) for d in lanes}  # range of the cars' start positions
        if c.fast_traffic:
            lane_speed, spawn = fast_lane_plan(
                rng, self.ego_s[0], self.ego_s[-1], self.ego_cruise, c.num_frames * c.dt,
                c.num_moving_cars // 4 + 1)
        lane_cars = {d: [] for d in lanes}  # car following: (agent, s, v, turning)
        for k in range(c.num_moving_cars):
            d = lanes[k % 4]
            reverse = d > 0
            if c.fast_traffic:
                speed = lane_speed[d] + (0.0 if d == -1.75 else rng.uniform(-0.3, 0.3))
                v = np.full(len(t), speed)
            else:
                speed = lane_speed[d] + rng.uniform(-0.3, 0.3)
                v = self._speed_profile(len(t), speed, 0.3)
            lo, hi = spawn[d]
            # fast traffic: little jitter, the slots are already a car-following gap apart
            s0 = lo + (k // 4 + rng.uniform(0, 0.15 if c.fast_traffic else 0.6)) * (
                hi - lo) / max(1, c.num_moving_cars // 4 + 1)
            if c.fast_traffic and d == -1.75:  # the ego's platoon: every FAST_PLATOON_GAP m
                slot = k // 4
                s0 = self.ego_s[0] + (1 - 2 * (slot % 2)) * FAST_PLATOON_GAP * (slot // 2 + 1)
            travel = np.concatenate([[0.0], np.cumsum(v[:-1] * c.dt)])
            s = s0 - travel if reverse else s0 + travel
            agent = self._add(0, s, np.full(len(t), d), reverse)
            turning = rng.random() < c.turning_fraction
            if c.car_following:
                lane_cars[d].append((agent, s, v, turning))
            elif turning:
                self._turn_off(agent, v)
        if c.car_following:
            for d, cars in lane_cars.items():
                self._follow_lane(d, cars)
        parked = {-9.6: [], 9.6: []}
        for _ in range(c.num_parked_cars):
            d = rng.choice([-9.6, 9.6])
            s0 = rng.uniform(s_lo, s_hi)
            if c.car_following:  # 6.5 m apart at least (centres), a few tries
                for _ in range(20):
                    if all(abs(s0 - o) >= 6.5 for o in parked[float(d)]):
                        break
                    s0 = rng.uniform(s_lo, s_hi)
                else:
                    continue
                parked[float(d)].append(s0)
            s = np.full(len(t), s0)
            self._add(0, s, np.full(len(t), d), bool(rng.random() < 0.5),
                      active=np.ones(len(t), bool))
        for _ in range(c.num_pedestrians):
            side = rng.choice([-1.0, 1.0])
            s0 = rng.uniform(s_lo, s_hi)
            if rng.random() < 0.2:  # crossing the road from one sidewalk to the other
                start = rng.uniform(0, t[-1] / 2)
                d = np.clip(side * 12.0 - side * 1.3 * (t - start), -12.0, 12.0)
                self._add(1, np.full(len(t), s0), d, False)
            else:
                v = 0.0 if rng.random() < 0.25 else rng.uniform(0.8, 1.6)
                direction = rng.choice([-1.0, 1.0])
                s = s0 + direction * v * t
                self._add(1, s, np.full(len(t), side * rng.uniform(11.5, 13.0)),
                          direction < 0)
        for _ in range(c.num_cyclists):
            side = rng.choice([-1.0, 1.0])
            v = rng.uniform(3.0, 6.5)
            s0 = rng.uniform(s_lo, s_hi)
            reverse = side > 0
            s = s0 - v * t if reverse else s0 + v * t
            self._add(2, s, np.full(len(t), side * 7.6), reverse)

    def _make_fast_crossers(self, rng: np.random.Generator) -> None:
        """Cyclists crossing the road at right angles, fast (see :class:`WorldConfig`), each
        at a random place ahead of or behind the ego and a random start time."""
        n, t = self.cfg.num_frames, self.t
        s_lo, s_hi = self.span
        for _ in range(self.cfg.num_fast_crossers):
            speed = rng.uniform(8.0, 13.0)
            side = rng.choice([-1.0, 1.0])
            half = 22.0  # from d = ±22 m to ∓22 m: kerb to kerb plus 10 m each side
            start = rng.uniform(0.0, max(t[-1] - 2 * half / speed, 0.0))
            d = side * (half - speed * (t - start))
            active = (t >= start) & (np.abs(d) <= half)
            if not active.any():
                continue
            s = np.full(n, rng.uniform(s_lo + 40.0, s_hi - 40.0))
            agent = self._add(2, s, np.clip(d, -half, half), False,
                              size=self._size(2, rng), active=active)
            # heading across the road, in the direction of travel
            x, y, h = self.road.point(s, d)
            agent.yaw = (h - side * math.pi / 2 + math.pi) % (2 * math.pi) - math.pi
            agent.x, agent.y = x, y

    def _turn_off(self, agent: Agent, v: np.ndarray, k0: Optional[int] = None,
                  sign: Optional[float] = None) -> None:
        """From frame ``k0`` (random if None) on, the car turns at constant rate by ±90°
        (``sign`` −1: right, clockwise; random if None) and drives on."""
        n = len(agent.x)
        if k0 is None:
            k0 = int(self.rng.integers(n // 4, 3 * n // 4))
        if sign is None:
            sign = self.rng.choice([-1.0, 1.0])
        omega = sign * max(v[k0], 3.0) / 9.0
        x, y, yaw = agent.x.copy(), agent.y.copy(), agent.yaw.copy()
        turned = 0.0
        for k in range(k0 + 1, n):
            step = omega * self.cfg.dt
            if abs(turned) < math.pi / 2:
                yaw[k] = yaw[k - 1] + step
                turned += step
            else:
                yaw[k] = yaw[k - 1]
            x[k] = x[k - 1] + v[k - 1] * self.cfg.dt * math.cos(yaw[k - 1])
            y[k] = y[k - 1] + v[k - 1] * self.cfg.dt * math.sin(yaw[k - 1])
        agent.x, agent.y = x, y
        agent.yaw = (yaw + math.pi) % (2 * math.pi) - math.pi

    def _follow_lane(self, d: float, cars: list) -> None:
        """Car following in the lane at offset ``d`` (see :class:`WorldConfig`): front to
        back, each car's speed is bounded by the gap to the car ahead while that car is in
        the lane; then the turning cars turn right and leave the scene off the road."""
        n, dt = self.cfg.num_frames, self.cfg.dt
        direction = -1.0 if d > 0 else 1.0  # progress along the lane = direction · s
        cars = sorted(cars, key=lambda c: -direction * c[1][0])
        lead = None  # the car ahead: Leader(progress, in lane, half length)
        for agent, s_want, v_want, turning in cars:
            k0 = int(self.rng.integers(n // 4, 3 * n // 4)) if turning else None
            half = agent.size[0] / 2
            p, v = follow_leader(direction * s_want[0], v_want, dt, lead, half)
            agent.x, agent.y, agent.yaw = self._road_pose(direction * p, np.full(n, d), d > 0)
            in_lane = np.ones(n, bool)
            if turning:
                self.turning_ids.add(agent.track_id)
                self._turn_off(agent, v, k0, -1.0)
                s_now, d_now = self.road.frame_of(agent.x, agent.y)
                p = direction * s_now
                in_lane = np.abs(d_now - d) < 2.5
                gone = (np.arange(n) > k0) & (np.abs(d_now) > TURN_EXIT_OFFSET)
                agent.active = agent.active & ~np.maximum.accumulate(gone)
            # the car ahead stays an obstacle while in the lane, also where it is not
            # active (a short-lived agent's trajectory still exists)
            lead = Leader(p, in_lane, half)

    # -- clutter --------------------------------------------------------------------------
    def _make_clutter(self) -> None:
        c, rng = self.cfg, self.rng
        s_lo, s_hi = self.span
        for _ in range(c.num_poles):
            d = rng.choice([-1, 1]) * rng.uniform(13.8, 14.5)
            self._static('pole', rng.uniform(s_lo, s_hi), d, 0.0,
                         shapes.pole(rng.uniform(0.1, 0.25), rng.uniform(3.0, 7.0)), 0.6)
        for _ in range(c.num_walls):
            d = rng.choice([-1, 1]) * rng.uniform(15.0, 17.0)
            self._static('wall', rng.uniform(s_lo, s_hi), d, 0.0,
                         shapes.wall(rng.uniform(8.0, 25.0), 0.3, rng.uniform(1.5, 3.5)), 0.25)
        for _ in range(c.num_blobs):
            d = rng.choice([-1, 1]) * rng.uniform(17.5, 22.0)
            self._static('vegetation', rng.uniform(s_lo, s_hi), d, 0.0,
                         shapes.blob(rng.uniform(0.6, 2.0), rng), 0.15)

    def _static(self, kind, s, d, yaw_offset, mesh, reflectivity) -> None:
        x, y, h = self.road.point(np.array([s]), np.array([d]))
        self.statics.append(StaticObject(kind, float(x[0]), float(y[0]),
                                         float(h[0] + yaw_offset), mesh, reflectivity))
