"""Persistent false positives of a simulated detector: static clutter that looks like a class.

A real detector fires on the same bush, pole or wall corner frame after frame, with scores
that overlap those of true objects; tracks born from such false positives are long and well
observed. This module simulates that (detector preset ``waymo_offline_v2``).

Per sequence, **sites** are drawn on the static scene: every ``stride`` frames,
``Poisson(rate)`` points are picked among the points that are above the ground, within
``max_range`` metres and outside every GT box, and each becomes a site fixed in the **world**
frame, with a class (``class_probs``), a class-prior size (× U(0.85, 1.15) per axis), a world
yaw, and a latent quality ``q ~ Beta(quality_beta)`` (the same role as the true IoU of a
true positive in the score model). Per frame, in the frame's **ego** frame:

* the site's box (its world pose moved into the ego frame, bottom on the ground estimate)
  collects the points inside it; a site is *visible* with ≥ ``min_points`` of them and none of
  them inside a GT box;
* an on/off Markov chain per site (mean run lengths ``on_run`` and ``off_run`` frames, in
  the stationary state at the start) decides whether it fires while visible, so false
  positives come in runs of consecutive frames;
* a firing site gives one box **fitted to its points**: centre ``x, y`` = mean of its
  points + N(0, ``centre_sigma``), the site's size × (1 + N(0, 0.02)), the site's yaw +
  N(0, ``yaw_sigma``) (stable over time), and the score of the shared score model with
  quality ``q + N(0, 0.05)`` and the box's point count.

Boxes are LiDAR ``(x, y, z_bottom, l, w, h, yaw)``, metres and radians.
"""
import math
from dataclasses import dataclass
from typing import List, NamedTuple, Tuple

import numpy as np

from ..geometry import point_box_pairs


@dataclass
class PersistentClutterConfig:
    """Parameters of the persistent false positives (see module docstring).

    Attributes:
        rate: expected new sites per sampled frame.
        stride: frames between two site samplings.
        max_range: sites are drawn within this distance of the ego, metres.
        min_points: points a site needs to be visible.
        on_run, off_run: mean lengths of the firing / silent runs, frames.
        quality_beta: ``(a, b)`` of the latent quality of a site.
        centre_sigma: noise of the fitted centre, metres.
        yaw_sigma: per-frame yaw noise, radians.
        class_probs: probability of each class (Car, Pedestrian, Cyclist).
        ground_clearance: points this far above the ground estimate are candidates, metres.
    """

    rate: float = 1.2
    stride: int = 20
    max_range: float = 60.0
    min_points: int = 10
    on_run: float = 25.0
    off_run: float = 8.0
    quality_beta: Tuple[float, float] = (3.0, 3.0)
    centre_sigma: float = 0.05
    yaw_sigma: float = 0.05
    class_probs: Tuple[float, float, float] = (0.45, 0.4, 0.15)
    ground_clearance: float = 0.4


class Sites(NamedTuple):
    """The sites of one sequence (``S`` rows; world frame)."""

    xy: np.ndarray       #: (S, 2) world centre, metres
    yaw: np.ndarray      #: (S,) world yaw, radians
    size: np.ndarray     #: (S, 3) l, w, h, metres
    label: np.ndarray    #: (S,) int64 class index
    quality: np.ndarray  #: (S,) latent quality in [0, 1]


class SiteDetections(NamedTuple):
    """False positives of one frame (``K`` rows, ego frame)."""

    boxes: np.ndarray     #: (K, 7)
    labels: np.ndarray    #: (K,) int64
    quality: np.ndarray   #: (K,) latent quality for the score model
    num_points: np.ndarray  #: (K,) points inside each box


def ground_height(points: np.ndarray) -> float:
    """Ground estimate of a frame: the 10th percentile of the point heights, metres."""
    return float(np.percentile(points[:, 2], 10)) if len(points) else 0.0


def draw_sites(frames: List[Tuple[np.ndarray, np.ndarray, np.ndarray]],
               size_priors: List[Tuple[float, float, float]], cfg: PersistentClutterConfig,
               rng: np.random.Generator) -> Sites:
    """Sites from the sampled frames.

    Args:
        frames: per sampled frame ``(points (N, C) ego, gt_index (N,) index of the GT box
            holding each point or −1, ego2world (4, 4))``.
        size_priors: ``(l, w, h)`` per class, metres.
        cfg: the parameters.
        rng: random generator (seeded per sequence by the caller).
    """
    xy, yaw, size, label, quality = [], [], [], [], []
    for points, gt_index, pose in frames:
        count = rng.poisson(cfg.rate)
        if count == 0 or len(points) == 0:
            continue
        ground = ground_height(points)
        cand = np.flatnonzero((points[:, 2] > ground + cfg.ground_clearance) & (gt_index < 0)
                              & (np.hypot(points[:, 0], points[:, 1]) < cfg.max_range))
        if cand.size == 0:
            continue
        pick = points[rng.choice(cand, size=min(count, cand.size), replace=False), :3]
        world = pick.astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]
        for p in world:
            c = int(rng.choice(3, p=cfg.class_probs))
            xy.append(p[:2])
            yaw.append(rng.uniform(-math.pi, math.pi))
            size.append(np.asarray(size_priors[c]) * rng.uniform(0.85, 1.15, 3))
            label.append(c)
            quality.append(rng.beta(*cfg.quality_beta))
    return Sites(np.asarray(xy, np.float64).reshape(-1, 2), np.asarray(yaw, np.float64),
                 np.asarray(size, np.float64).reshape(-1, 3), np.asarray(label, np.int64),
                 np.asarray(quality, np.float64))


def initial_state(num_sites: int, cfg: PersistentClutterConfig,
                  rng: np.random.Generator) -> np.ndarray:
    """``(S,)`` bool on/off states drawn from the chain's stationary distribution."""
    return rng.random(num_sites) < cfg.on_run / (cfg.on_run + cfg.off_run)


def step_state(state: np.ndarray, cfg: PersistentClutterConfig,
               rng: np.random.Generator) -> np.ndarray:
    """One step of the on/off chains (leave 'on' with ``1/on_run``, 'off' with
    ``1/off_run``)."""
    flip = rng.random(state.size) < np.where(state, 1.0 / cfg.on_run, 1.0 / cfg.off_run)
    return state ^ flip


def site_detections(sites: Sites, firing: np.ndarray, points: np.ndarray,
                    gt_index: np.ndarray, ego2world: np.ndarray,
                    cfg: PersistentClutterConfig, rng: np.random.Generator) -> SiteDetections:
    """False positives of one frame.

    Args:
        sites: the sequence's sites.
        firing: ``(S,)`` bool, the on/off state of each site this frame.
        points: ``(N, C)`` ego-frame points of the frame.
        gt_index: ``(N,)`` GT box holding each point, −1 if none.
        ego2world: ``(4, 4)`` pose of the frame.
        cfg: the parameters.
        rng: random generator.
    """
    empty = SiteDetections(np.zeros((0, 7)), np.zeros(0, np.int64), np.zeros(0),
                           np.zeros(0, np.int64))
    world2ego = np.linalg.inv(ego2world)
    xy = sites.xy @ world2ego[:2, :2].T + world2ego[:2, 3]
    live = np.flatnonzero(firing & (np.hypot(xy[:, 0], xy[:, 1]) < cfg.max_range + 15.0))
    if live.size == 0 or len(points) == 0:
        return empty
    ego_yaw = sites.yaw[live] + math.atan2(world2ego[1, 0], world2ego[0, 0])
    boxes = np.c_[xy[live], np.full(live.size, ground_height(points)), sites.size[live],
                  ego_yaw]
    pairs = point_box_pairs(points[:, :3].astype(np.float32), boxes.astype(np.float32))
    pi, bi = np.asarray(pairs.point_idx), np.asarray(pairs.box_idx)
    count = np.bincount(bi, minlength=live.size)
    on_gt = np.bincount(bi, weights=(gt_index[pi] >= 0).astype(float), minlength=live.size)
    ok = (count >= cfg.min_points) & (on_gt == 0)
    if not ok.any():
        return empty
    mean_x = np.bincount(bi, weights=points[pi, 0], minlength=live.size)
    mean_y = np.bincount(bi, weights=points[pi, 1], minlength=live.size)
    k = np.flatnonzero(ok)
    out = boxes[k].copy()
    out[:, 0] = mean_x[k] / count[k] + rng.normal(0, cfg.centre_sigma, k.size)
    out[:, 1] = mean_y[k] / count[k] + rng.normal(0, cfg.centre_sigma, k.size)
    out[:, 3:6] *= 1 + rng.normal(0, 0.02, (k.size, 3))
    out[:, 6] = (out[:, 6] + rng.normal(0, cfg.yaw_sigma, k.size) + math.pi) % (
        2 * math.pi) - math.pi
    quality = np.clip(sites.quality[live[k]] + rng.normal(0, 0.05, k.size), 0.0, 1.0)
    return SiteDetections(out, sites.label[live[k]], quality, count[k].astype(np.int64))
