"""A calibrated error model that turns GT (+ points) into base detections.

It stands in for a trained offline detector until one exists. Per GT box with ``n`` LiDAR
points (all in the frame's ego frame):

* **detection**: probability ``p_max · σ(k · (log(1+n) − log(1+n50)))`` (``p_zero`` for
  empty boxes), so boxes with ≤ 5 points are mostly missed; per track, "blackouts" (missed for
  3–10 consecutive frames) start with ``blackout_prob`` per frame.
* **box error** = per-frame noise that shrinks with points (centre ``σ_c / √(1 + n/n_ref)``
  plus a floor, relative size ``σ_s``, yaw ``σ_yaw``) **plus per-track errors that temporal
  averaging cannot remove**: a persistent size scale, z offset and heading bias per track, and
  an AR(1) drifting centre offset (box frame, coefficient ``drift_rho``). Heading flips by π
  with ``flip_prob``.
* **score** = ``σ(a · (IoU_true − 0.5) + b · log(1+n)/log(201) + c + ε)``: correlated with the
  box's true quality; **class confusion** with ``confusion``; NMS-style **duplicates** (a
  shifted copy with a lower score) with ``duplicate_prob``.
* **false positives** on clutter: ``fp_per_frame`` (Poisson) boxes centred on points that are
  above the ground and outside every GT box (walls, poles, vegetation), drawn afresh every
  frame. Their score is ``Beta(fp_score_beta)`` (preset ``waymo_offline``, v1), or — with
  ``fp_quality_beta`` set (v2) — the same score model as true positives with a latent
  quality ``q ~ Beta(fp_quality_beta)`` in place of the true IoU, so that TP and FP scores
  overlap.
* **persistent false positives** (``persistent``, v2): static clutter sites that fire over
  runs of consecutive frames with boxes fitted to their points
  (:mod:`.persistent_clutter`), so FP-born tracks have long multi-observation histories.

* **v3 box errors and scores** (``visibility``): errors from what the sensor sees and a
  score only partly about the box's quality (:mod:`.visibility_errors`); the score's quality
  is then the latent of that module instead of the true IoU.

Presets: ``waymo_offline_v3`` (the default: v2's detection and false-positive models with the
v3 box errors and scores), ``waymo_offline_v2`` (persistent FPs, overlapping scores) and
``waymo_offline`` (v1), the last two kept to reproduce earlier numbers. All were tuned on the
``bench`` train seeds only (v3 with ``benchmarks/bench_detector_realism.py``, the others with
``tools/analysis_tools/tune_simulated_detector.py``).

Deterministic for a given ``seed`` and sequence name. Nothing here is used at inference
of the later stages; it only writes detection files.
"""
import math
import zlib
from dataclasses import dataclass, field
from typing import Dict, Optional

import numpy as np

from ..geometry import iou_3d, points_in_boxes_index, wrap_yaw
from ..structures import FrameDetections, Sequence, SequenceDetections
from .persistent_clutter import (
    PersistentClutterConfig,
    draw_sites,
    initial_state,
    site_detections,
    step_state,
)
from .visibility_errors import (
    VisibilityErrorModel,
    box_visibility,
    latent_quality,
    new_track_state,
    perturb_box,
    step_track_state,
)


@dataclass
class ClassErrorModel:
    """Error model of one class (metres, radians; see module docstring)."""

    n50: float = 8.0
    k: float = 2.2
    p_max: float = 0.97
    p_zero: float = 0.01
    blackout_prob: float = 0.01
    sigma_centre: float = 0.15
    centre_floor: float = 0.03
    n_ref: float = 60.0
    sigma_size: float = 0.025
    sigma_yaw: float = 0.05
    flip_prob: float = 0.02
    bias_size: float = 0.025
    bias_z: float = 0.042
    bias_yaw: float = 0.03
    drift_sigma: float = 0.06
    drift_rho: float = 0.92
    confusion: float = 0.0
    size_prior: tuple = (4.5, 1.9, 1.6)


def _waymo_offline_models() -> Dict[int, ClassErrorModel]:
    return {0: ClassErrorModel(),
            1: ClassErrorModel(n50=10.0, sigma_centre=0.086, centre_floor=0.03, n_ref=30.0,
                               sigma_size=0.025, sigma_yaw=0.15, flip_prob=0.04,
                               bias_size=0.025, bias_z=0.028, bias_yaw=0.1, drift_sigma=0.028,
                               confusion=0.04, size_prior=(0.8, 0.8, 1.75)),
            2: ClassErrorModel(n50=10.0, sigma_centre=0.107, centre_floor=0.03, n_ref=30.0,
                               sigma_size=0.025, sigma_yaw=0.12, flip_prob=0.05,
                               bias_size=0.025, bias_z=0.035, bias_yaw=0.06, drift_sigma=0.04,
                               confusion=0.06, size_prior=(1.8, 0.7, 1.7))}


@dataclass
class SimulatedDetectorConfig:
    """All parameters. The default (``waymo_offline``) was tuned on the ``bench`` **train**
    split (seeds 1–3; val seeds untouched) to vehicle L1 3D AP ≈ 0.79, in the range of an
    offline detector on Waymo; the val numbers are reported by
    ``tools/analysis_tools/evaluate.py``."""

    classes: Dict[int, ClassErrorModel] = field(default_factory=_waymo_offline_models)
    score_a: float = 6.0
    score_b: float = 2.0
    score_c: float = -0.8
    score_noise: float = 0.5
    duplicate_prob: float = 0.03
    fp_per_frame: float = 4.0
    fp_class_probs: tuple = (0.4, 0.4, 0.2)
    fp_score_beta: tuple = (1.5, 5.0)
    ground_clearance: float = 0.4
    fp_quality_beta: Optional[tuple] = None
    persistent: Optional[PersistentClutterConfig] = None
    visibility: Optional[Dict[int, VisibilityErrorModel]] = None


def _v2() -> SimulatedDetectorConfig:
    """Preset ``waymo_offline_v2``: persistent clutter FPs, FP scores from the TP score
    model (tuned on the bench train seeds with
    ``tools/analysis_tools/tune_simulated_detector.py``)."""
    return SimulatedDetectorConfig(
        fp_per_frame=0.8, fp_quality_beta=(2.0, 4.0),
        persistent=PersistentClutterConfig(rate=2.5, class_probs=(0.55, 0.3, 0.15),
                                           quality_beta=(2.5, 3.5)))


def _v3() -> SimulatedDetectorConfig:
    """Preset ``waymo_offline_v3``: v2's detection and false-positive models, box errors
    from what the sensor sees (:mod:`.visibility_errors`) and scores only as informative about
    box quality as a real detector's (tuned on the bench train seeds with
    ``benchmarks/bench_detector_realism.py``)."""
    cfg = _v2()
    cfg.visibility = {
        0: VisibilityErrorModel(),
        1: VisibilityErrorModel(
            pull=(0.10, 0.10), extent_gain=(0.0, 0.0), bias_centre=(0.025, 0.022),
            drift_centre=(0.04, 0.035), white_centre=(0.05, 0.045), n_ref=30.0,
            bias_z=0.03, drift_z=0.035, white_z=0.03, bias_size=(0.21, 0.19, 0.045),
            drift_size=0.05, white_size=0.02, bias_yaw=0.09, drift_yaw=0.12, white_yaw=0.15,
            flip_prob=0.04, score_weight=0.0),
        2: VisibilityErrorModel(
            pull=(0.04, 0.06), extent_gain=(0.03, 0.0), bias_centre=(0.02, 0.015),
            drift_centre=(0.04, 0.03), white_centre=(0.06, 0.04), n_ref=30.0,
            bias_z=0.035, drift_z=0.04, white_z=0.035, bias_size=(0.05, 0.19, 0.04),
            drift_size=0.015, white_size=0.01, bias_yaw=0.02, drift_yaw=0.04, white_yaw=0.07,
            flip_prob=0.001, score_weight=0.7)}
    return cfg


PRESETS = {'waymo_offline': SimulatedDetectorConfig(), 'waymo_offline_v2': _v2(),
           'waymo_offline_v3': _v3()}
DEFAULT_PRESET = 'waymo_offline_v3'


class SimulatedDetector:
    """Simulated base detector (no registry needed; deterministic per seed and sequence).

    Args:
        config: error model (default: the ``waymo_offline_v2`` preset).
        seed: base random seed, combined with each sequence's name.
    """

    def __init__(self, *, config: Optional[SimulatedDetectorConfig] = None,
                 seed: int = 0) -> None:
        self.config = config or PRESETS[DEFAULT_PRESET]
        self.seed = int(seed)

    def detect_sequence(self, seq: Sequence, load_points: bool = True) -> SequenceDetections:
        """Detections of every frame of ``seq`` (which must carry GT); ego frames."""
        cfg = self.config
        rng = np.random.default_rng([self.seed, zlib.crc32(seq.name.encode())])
        state: Dict[str, dict] = {}
        frames = []
        for i, frame in enumerate(seq.frames):
            if frame.gt is None:
                raise ValueError(f'sequence {seq.name!r}: frames[{i}] has no GT; the '
                                 'simulated detector needs GT')
        pc = cfg.persistent if load_points else None
        if pc is not None:
            site_rng = np.random.default_rng([self.seed, zlib.crc32(seq.name.encode()), 1])
            sampled = {}  # frame → (points, GT index of each point), reused by the main loop
            for i in range(0, len(seq), pc.stride):
                pts = seq.load_points(i)
                sampled[i] = (pts, self._gt_index(pts, seq.frames[i].gt))
            sites = draw_sites([(*sampled[i], seq.poses[i]) for i in sampled],
                               [cfg.classes[c].size_prior for c in range(3)], pc, site_rng)
            firing = initial_state(len(sites.label), pc, site_rng)
        for i, frame in enumerate(seq.frames):
            gt_index = None
            if pc is not None and i in sampled:
                points, gt_index = sampled.pop(i)
            elif load_points:
                points = seq.load_points(i)
                if pc is not None or cfg.visibility is not None:
                    gt_index = self._gt_index(points, frame.gt)
            else:
                points = None
            det = self._frame(frame.gt, points, gt_index, state, rng, cfg)
            if pc is not None:
                extra = site_detections(sites, firing, points, gt_index, seq.poses[i], pc,
                                        site_rng)
                firing = step_state(firing, pc, site_rng)
                if len(extra.labels):
                    scores = [self._score(q, n, site_rng) for q, n in zip(extra.quality,
                                                                          extra.num_points)]
                    det = FrameDetections(np.concatenate([det.bboxes_3d, extra.boxes]),
                                          np.concatenate([det.scores, scores]),
                                          np.concatenate([det.labels, extra.labels]))
            frames.append(det)
        return SequenceDetections(seq.name, frames, dict(
            detector='SimulatedDetector', seed=self.seed, classes=list(seq.classes)),
            timestamps=seq.timestamps)

    # ----------------------------------------------------------------------------------
    @staticmethod
    def _gt_index(points: np.ndarray, gt) -> np.ndarray:
        if len(gt) == 0 or len(points) == 0:
            return np.full(len(points), -1, np.int64)
        return np.asarray(points_in_boxes_index(points[:, :3], gt.bboxes_3d))

    def _score(self, quality: float, num_points: int, rng) -> float:
        """The score model: ``σ(a·(q − 0.5) + b·log(1+n)/log(201) + c + ε)``."""
        cfg = self.config
        return 1 / (1 + math.exp(-(cfg.score_a * (float(quality) - 0.5) + cfg.score_b
                                   * math.log1p(num_points) / math.log(201) + cfg.score_c
                                   + rng.normal(0, cfg.score_noise))))

    def _track_state(self, tid: str, label: int, rng, state: dict) -> dict:
        if tid not in state:
            m = self.config.classes[label]
            state[tid] = dict(scale=1.0 + rng.normal(0, m.bias_size, 3),
                              dz=rng.normal(0, m.bias_z), dyaw=rng.normal(0, m.bias_yaw),
                              drift=np.zeros(2), blackout=0)
            if self.config.visibility is not None:
                state[tid]['v3'] = new_track_state(self.config.visibility[label], rng)
        return state[tid]

    def _frame(self, gt, points, gt_index, state, rng, cfg) -> FrameDetections:
        kept = []  # (gt index, label, noisy box, points, v3 latent quality or None)
        inside = None  # v3: the points of GT box j are points[order[lo[j]:hi[j]]]
        if cfg.visibility is not None and gt_index is not None:
            order = np.argsort(gt_index, kind='stable')  # stable: each box's points in order
            lo = np.searchsorted(gt_index[order], np.arange(len(gt)), 'left')
            hi = np.searchsorted(gt_index[order], np.arange(len(gt)), 'right')
            inside = (order, lo, hi)
        for j in range(len(gt)):
            label = int(gt.labels[j])
            m = cfg.classes[label]
            st = self._track_state(str(gt.track_ids[j]), label, rng, state)
            # the drift evolves every frame, seen or not
            if 'v3' in st:
                step_track_state(st['v3'], cfg.visibility[label], rng)
            else:
                st['drift'] = m.drift_rho * st['drift'] + math.sqrt(1 - m.drift_rho ** 2) * \
                    rng.normal(0, m.drift_sigma, 2)
            if st['blackout'] > 0:
                st['blackout'] -= 1
                continue
            if rng.random() < m.blackout_prob:
                st['blackout'] = int(rng.integers(3, 11))
                continue
            n = max(int(gt.num_lidar_pts[j]), 0)
            p = m.p_zero if n == 0 else m.p_max / (1 + math.exp(
                -m.k * (math.log1p(n) - math.log1p(m.n50))))
            if rng.random() < p:
                if 'v3' in st:
                    vm = cfg.visibility[label]
                    vis = (None if inside is None else box_visibility(
                        points[inside[0][inside[1][j]:inside[2][j]]], gt.bboxes_3d[j]))
                    box = perturb_box(gt.bboxes_3d[j], n, vis, st['v3'], vm, rng)
                    q = latent_quality(float(np.hypot(*(box[:2] - gt.bboxes_3d[j, :2]))),
                                       st['v3'], vm)
                    kept.append((j, label, box, n, q))
                else:
                    kept.append((j, label, self._noisy_box(gt.bboxes_3d[j], n, st, m, rng),
                                 n, None))
        boxes, scores, labels = [], [], []
        if kept:
            noisy = np.array([k[2] for k in kept])
            # v1 / v2: the score's quality is the true 3D IoU; v3: the latent quality
            true_iou = (iou_3d(noisy, gt.bboxes_3d[[k[0] for k in kept]], aligned=True)
                        if cfg.visibility is None else [k[4] for k in kept])
            for (_, label, box, n, _), q in zip(kept, true_iou):
                score = self._score(q, n, rng)
                if rng.random() < cfg.classes[label].confusion:
                    label = int(rng.choice([c for c in (0, 1, 2) if c != label and c != 0]
                                           or [label]))
                boxes.append(box)
                scores.append(score)
                labels.append(label)
                if rng.random() < cfg.duplicate_prob:
                    dup = box.copy()
                    ang = rng.uniform(0, 2 * math.pi)
                    dup[:2] += rng.uniform(0.3, 0.8) * np.array([math.cos(ang), math.sin(ang)])
                    boxes.append(dup)
                    scores.append(score * rng.uniform(0.3, 0.7))
                    labels.append(label)
        if points is not None:
            self._false_positives(gt, points, gt_index, rng, cfg, boxes, scores, labels)
        if not boxes:
            return FrameDetections.empty()
        return FrameDetections(np.array(boxes), np.array(scores), np.array(labels))

    @staticmethod
    def _noisy_box(gt_box, n, st, m, rng) -> np.ndarray:
        box = gt_box.astype(np.float64).copy()
        sigma = m.sigma_centre / math.sqrt(1 + n / m.n_ref) + m.centre_floor
        local = st['drift'] + rng.normal(0, sigma, 2)
        c, s = math.cos(box[6]), math.sin(box[6])
        box[0] += c * local[0] - s * local[1]
        box[1] += s * local[0] + c * local[1]
        box[2] += st['dz'] + rng.normal(0, sigma * 0.4)
        box[3:6] *= st['scale'] * (1 + rng.normal(0, m.sigma_size, 3))
        box[3:6] = np.maximum(box[3:6], 0.2)
        yaw_sigma = m.sigma_yaw / math.sqrt(1 + n / m.n_ref)
        box[6] += st['dyaw'] + rng.normal(0, yaw_sigma)
        if rng.random() < m.flip_prob:
            box[6] += math.pi
        box[6] = float(wrap_yaw(np.array(box[6])))
        return box

    def _false_positives(self, gt, points, gt_index, rng, cfg, boxes, scores, labels) -> None:
        """Fresh false positives of one frame; ``gt_index`` (the GT box of each point, or
        None: computed here for the points above the ground only)."""
        count = rng.poisson(cfg.fp_per_frame)
        if count == 0 or points is None or len(points) == 0:  # no points: nothing to mistake
            return
        ground = np.percentile(points[:, 2], 10)
        above = points[:, 2] > ground + cfg.ground_clearance
        high = points[above]
        if len(high) == 0:
            return
        outside = high[(self._gt_index(high, gt) if gt_index is None else gt_index[above]) < 0]
        if len(outside) == 0:
            return
        for p in outside[rng.choice(len(outside), size=min(count, len(outside)),
                                    replace=False)]:
            label = int(rng.choice(3, p=cfg.fp_class_probs))
            size = np.array(cfg.classes[label].size_prior) * rng.uniform(0.85, 1.15, 3)
            box = np.array([p[0], p[1], ground, *size, rng.uniform(-math.pi, math.pi)])
            boxes.append(box)
            if cfg.fp_quality_beta is None:
                scores.append(float(rng.beta(*cfg.fp_score_beta)))
            else:
                near = int(np.sum(np.hypot(high[:, 0] - p[0], high[:, 1] - p[1]) < 1.0))
                scores.append(self._score(rng.beta(*cfg.fp_quality_beta), near, rng))
            labels.append(label)

