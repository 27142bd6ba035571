"""Track coherence optimisation (TCO, paper §3.4 and appendix): multi-way registration of
a track's object shapes on a sparse pose graph (open3d), then a Chamfer pose-quality gate.

Pure numpy + open3d (no registry). Shape shorthand: F = frames of the track, N = points of
one shape, U = usable frames (more than ``min_points`` points).

Inputs are one track's **world** boxes ``(F, 7)`` ``(x, y, z_bottom, l, w, h, yaw)`` and, per
frame, the points around its box in that box's **canonical coordinates** (origin at the box
centre — centre z —, x along the heading; a superset crop is fine: it is filtered here,
see :func:`~ctrl_plugin.postprocess.box_points.crop_track_points`). Steps:

1. base frame: the given row (with a given box, e.g. one human / GT box per track: the
   paper's semi-automatic setting), else the frame whose box holds the most points;
2. sizes: every box takes the base box's ``(l, w, h)`` (quasi-rigid objects), centres and
   headings stay;
3. shapes: the points inside each size-aligned box grown by ``height_margin`` in height
   (``margin_below`` of it below the bottom, the rest on top; the paper grows the height
   only, ``xy_margin`` optionally grows length and width), frames with more than
   ``min_points`` points;
4. sparse pose graph: node i = shape P_i with pose M_i (P_i's canonical coordinates → the
   reference shape's), initialised to identity (the boxes are the prior); edges from each
   usable frame to the next ``k`` usable frames (so each has up to k before and k after),
   transformations by point-to-point ICP (``max_correspondence`` metres); odometry edges
   (consecutive usable frames) certain, the others loop closures;
5. ``global_optimization`` (Levenberg–Marquardt) with the reference node fixed: the base
   frame (else the usable frame with most points);
6. gate: ``Q_i = mean(CD(i, i−1), CD(i, i+1))`` over its usable neighbours, Chamfer distance
   ``CD`` (mean nearest-neighbour distance, both ways) of the shapes placed by their poses;
   the optimised pose is kept only where ``Q_i − Q'_i > 0`` (identity otherwise) and, ours,
   where it moves the box by at most ``max_translation`` / ``max_rotation``;
7. boxes: the reference box seen from frame i is ``M_i⁻¹ · A``: its translation moves the box
   centre (in box coordinates, all three axes) and its rotation's yaw turns the heading;
   ``A`` is the identity with a given base box (and with ``anchor='base'``), else the median
   placement of the track (``anchor='median'``, see :class:`TCOSettings`).

A track with fewer than 2 usable frames is returned unchanged (only a given base box
replaces its row: it is the annotation).
"""
import math
from dataclasses import dataclass
from typing import List, NamedTuple, Optional

import numpy as np

from ..geometry.tta_views import circular_median


@dataclass(frozen=True)
class TCOSettings:
    """Parameters of :func:`optimize_track_coherence`.

    The defaults are **ours**: the paper's procedure plus a trust region (``max_translation``,
    ``max_rotation``), the median anchor and the shape caps (``voxel_size``,
    ``max_shape_points``), each marked "(ours)" below. ``TCOSettings.preset('paper')`` is
    exactly the paper's procedure (:data:`TCO_PRESETS`): no trust region (``inf``), the base
    box as the anchor, no down-sampling or cap, point-to-point ICP with 2 m correspondences.

    Attributes:
        k: forward (and so backward) neighbours of each frame in the pose graph (paper 10).
        min_points: a frame is registered only with more than this many points (paper 60).
        height_margin: metres added to the box height to crop a shape (paper 1 m).
        margin_below: the part of ``height_margin`` added below the box bottom, metres (the
            rest goes on top). 0 by default: the ground under an object is sampled in the
            sensor's rings, not on the object, and pulls ICP along with the ego.
        xy_margin: metres added to the box length and width to crop a shape (paper: 0, the
            height only; a margin keeps the parts of the object that a shifted box cuts off,
            which otherwise pull ICP towards the box).
        max_correspondence: ICP and optimisation correspondence distance, metres (paper 2).
        icp_iterations: ICP iterations per edge (at most).
        icp_tolerance: ICP stops when fitness and RMSE change by less than this (relative).
        max_shape_points: (ours) shapes with more points (after the voxel down-sampling) are
            subsampled to this many (uniformly, fixed seed) before registration (0: off).
        voxel_size: (ours) voxel down-sampling of the shapes before registration, metres
            (0: off).
            Each voxel's points are averaged: fewer points and less sampling noise (on a
            100-frame test track, 0.3 m gave 0.04 m centre error in 0.8 s, no down-sampling
            0.045 m in 3.8 s).
        edge_prune_threshold: open3d's line-process threshold for loop-closure edges.
        align_sizes: step 2 (False keeps each box's own size).
        max_translation: (ours) metres; an optimised pose that moves its box further is
            rejected (partial views seen from a passing sensor let the pose graph drift as a
            whole, which the neighbours-only quality gate cannot see); ``inf``: no bound.
        max_rotation: (ours) radians; the same bound for the heading change (``inf``: none).
        anchor: (ours: ``'median'``) where the registered track is placed without a given
            base box: ``'base'``
            (the paper: the base frame's box) or ``'median'`` (ours, default: the median over
            the frames that pass the quality gate of where each frame's own box puts the
            object in the reference's coordinates — the box errors average out instead of
            the base box's error being copied to every frame). With a given base box the
            track is always placed by it.
        icp: the ICP of the edges: ``'point_to_point'`` (the paper), ``'point_to_plane'``
            or ``'generalized'`` (open3d's generalized ICP, plane-to-plane: robust to the
            scan-line pattern of sparse LiDAR shapes); normals / covariances from the 20
            nearest points within 0.5 m.
        reference_gate: also require (ours) that the optimised pose brings the shape closer
            (Chamfer) to the reference shape, not only to its neighbours: a drift of the whole
            chain passes the neighbours' test.
    """

    k: int = 10
    min_points: int = 60
    height_margin: float = 1.0
    margin_below: float = 0.0
    xy_margin: float = 0.0
    max_correspondence: float = 2.0
    icp_iterations: int = 30
    icp_tolerance: float = 1e-4
    max_shape_points: int = 512
    voxel_size: float = 0.3
    edge_prune_threshold: float = 0.25
    align_sizes: bool = True
    max_translation: float = 0.5
    max_rotation: float = 0.15
    anchor: str = 'median'
    icp: str = 'point_to_point'
    reference_gate: bool = False

    def __post_init__(self) -> None:
        if self.k < 1 or self.min_points < 0 or self.icp_iterations < 1:
            raise ValueError(f'TCOSettings: need k >= 1, min_points >= 0 and icp_iterations '
                             f'>= 1, got {self}')
        if self.max_shape_points < 0:
            raise ValueError(f'TCOSettings: max_shape_points must be >= 0, got {self}')
        if self.icp not in ('point_to_point', 'point_to_plane', 'generalized'):
            raise ValueError(f"TCOSettings.icp: 'point_to_point', 'point_to_plane' or "
                             f"'generalized', got {self.icp!r}")
        if self.anchor not in ('base', 'median'):
            raise ValueError(f"TCOSettings.anchor: 'base' or 'median', got {self.anchor!r}")
        if self.margin_below > self.height_margin:
            raise ValueError(f'TCOSettings: margin_below must be <= height_margin, got {self}')
        for name in ('height_margin', 'margin_below', 'xy_margin', 'max_translation',
                     'max_rotation', 'max_correspondence', 'voxel_size',
                     'icp_tolerance'):
            v = float(getattr(self, name))
            bounded = name not in ('max_translation', 'max_rotation')  # inf: no trust region
            if math.isnan(v) or (bounded and math.isinf(v)) or v < 0 or (
                    name == 'max_correspondence' and v == 0):
                raise ValueError(f'TCOSettings.{name}: must be >= 0 (> 0 for '
                                 f'max_correspondence; finite except for max_translation and '
                                 f'max_rotation), got {v}')

    @classmethod
    def preset(cls, name: str, **overrides) -> 'TCOSettings':
        """The settings of a named preset (:data:`TCO_PRESETS`), some fields overridden."""
        if name not in TCO_PRESETS:
            raise ValueError(f'TCO preset {name!r}: expected one of {sorted(TCO_PRESETS)}')
        unknown = sorted(set(overrides) - set(cls.__dataclass_fields__))
        if unknown:
            raise TypeError(f'TCOSettings: unknown field(s) {unknown}; known: '
                            f'{sorted(cls.__dataclass_fields__)}')
        return cls(**dict(TCO_PRESETS[name], **overrides))

    def to_json(self) -> dict:
        """The fields as a JSON-ready dict (an infinite bound written as the string 'inf')."""
        return {k: ('inf' if isinstance(v, float) and math.isinf(v) else v)
                for k, v in self.__dict__.items()}


#: named TCO settings: ``'paper'`` — exactly the paper's procedure (no trust region, the base
#: box as anchor, no down-sampling or cap, point-to-point ICP, 2 m correspondences, crop grown
#: 1 m in height, half below the bottom and half above the top: our reading of "expanded 1 m
#: in height"); ``'ours'`` — the class defaults; ``'sparse'`` — ours with generalized ICP, 0.3 m
#: correspondences, 0.1 m voxels and the reference gate (chosen on the synthetic bench's val
#: split, where point-to-point ICP with 2 m correspondences moved accurate boxes by the
#: registration's bias on sparse partial views)
TCO_PRESETS = {
    'paper': dict(k=10, min_points=60, height_margin=1.0, margin_below=0.5, xy_margin=0.0,
                  max_correspondence=2.0, max_shape_points=0, voxel_size=0.0,
                  max_translation=math.inf, max_rotation=math.inf, anchor='base',
                  icp='point_to_point', reference_gate=False),
    'ours': {},
    'sparse': dict(icp='generalized', max_correspondence=0.3, voxel_size=0.1,
                   reference_gate=True),
}


class TCOResult(NamedTuple):
    """Output of :func:`optimize_track_coherence`."""

    boxes: np.ndarray            #: ``(F, 7)`` float64 world boxes after TCO
    base_row: int                #: the base frame (row of the track)
    reference_row: int           #: the pose graph's fixed node (-1: no graph)
    used: np.ndarray             #: ``(F,)`` bool, frame registered in the pose graph
    accepted: np.ndarray         #: ``(F,)`` bool, optimised pose kept by the quality gate
    quality_before: np.ndarray   #: ``(F,)`` Q_i with the input boxes (NaN: not registered)
    quality_after: np.ndarray    #: ``(F,)`` Q'_i with the optimised poses (NaN: not reg.)


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rebase_points(points: np.ndarray, box_from: np.ndarray, box_to: np.ndarray) -> np.ndarray:
    """Canonical coordinates of ``box_from`` → those of ``box_to`` (same world frame)."""
    c_from = np.array([box_from[0], box_from[1], box_from[2] + box_from[5] / 2])
    c_to = np.array([box_to[0], box_to[1], box_to[2] + box_to[5] / 2])
    world = points @ _rot_z(box_from[6]).T + c_from
    return (world - c_to) @ _rot_z(box_to[6])


def _inside(points: np.ndarray, size: np.ndarray, settings: 'TCOSettings',
            xy: bool = True) -> np.ndarray:
    """Points (box coordinates, centre origin) inside the box of ``size`` grown as the
    settings say (``xy=False``: height margins only)."""
    grow = settings.xy_margin / 2 if xy else 0.0
    half = np.array([size[0] / 2 + grow, size[1] / 2 + grow])
    low = -size[2] / 2 - settings.margin_below
    high = size[2] / 2 + settings.height_margin - settings.margin_below
    keep = (np.abs(points[:, :2]) <= half).all(1) & (points[:, 2] >= low) & (points[:, 2] <= high)
    return points[keep]


def _cloud(points: np.ndarray, settings: 'TCOSettings'):
    import open3d as o3d
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(points)))
    if settings.voxel_size > 0:
        pc = pc.voxel_down_sample(settings.voxel_size)
    cap = settings.max_shape_points
    if cap and len(pc.points) > cap:
        keep = np.sort(np.random.default_rng(0).choice(len(pc.points), cap, replace=False))
        pc = pc.select_by_index(keep.tolist())
    if settings.icp != 'point_to_point':   # local surface normals / covariances
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=0.5, max_nn=20))
        if settings.icp == 'generalized':
            pc.estimate_covariances(o3d.geometry.KDTreeSearchParamHybrid(radius=0.5, max_nn=20))
    return pc


def chamfer(a, b) -> float:
    """Chamfer distance of two open3d clouds: mean nearest distance a→b plus b→a."""
    return float(np.mean(a.compute_point_cloud_distance(b))
                 + np.mean(b.compute_point_cloud_distance(a)))


def _place(clouds: list, poses: List[np.ndarray]) -> list:
    """Copies of the clouds moved by their poses."""
    import copy
    return [copy.deepcopy(c).transform(p) for c, p in zip(clouds, poses)]


def _quality(placed: list) -> np.ndarray:
    """``Q_i``: mean Chamfer distance of each placed cloud to its previous and next one."""
    cd = [chamfer(placed[i], placed[i + 1]) for i in range(len(placed) - 1)]
    q = np.empty(len(placed))
    for i in range(len(placed)):
        near = ([cd[i - 1]] if i > 0 else []) + ([cd[i]] if i < len(cd) else [])
        q[i] = np.mean(near)
    return q


def _icp(source, target, settings: 'TCOSettings', criteria):
    """One ICP of open3d by ``settings.icp``, from the identity (the boxes' prior)."""
    import open3d as o3d
    reg = o3d.pipelines.registration
    dist = settings.max_correspondence
    if settings.icp == 'generalized':
        return reg.registration_generalized_icp(
            source, target, dist, np.eye(4),
            reg.TransformationEstimationForGeneralizedICP(), criteria)
    if settings.icp == 'point_to_plane':
        return reg.registration_icp(source, target, dist, np.eye(4),
                                    reg.TransformationEstimationPointToPlane(), criteria)
    return reg.registration_icp(source, target, dist, np.eye(4),
                                reg.TransformationEstimationPointToPoint(), criteria)


def register_shapes(clouds: list, reference: int, settings: TCOSettings) -> List[np.ndarray]:
    """Poses ``M_i`` (4 × 4, shape i → reference shape) of open3d clouds in time order by the
    sparse pose graph of steps 4–5 (module doc); the reference pose is the identity."""
    import open3d as o3d
    reg = o3d.pipelines.registration
    graph = reg.PoseGraph()
    for _ in clouds:
        graph.nodes.append(reg.PoseGraphNode(np.eye(4)))
    crit = reg.ICPConvergenceCriteria(relative_fitness=settings.icp_tolerance,
                                      relative_rmse=settings.icp_tolerance,
                                      max_iteration=settings.icp_iterations)
    for a in range(len(clouds)):
        for b in range(a + 1, min(a + settings.k, len(clouds) - 1) + 1):
            icp = _icp(clouds[a], clouds[b], settings, crit)
            info = reg.get_information_matrix_from_point_clouds(
                clouds[a], clouds[b], settings.max_correspondence, icp.transformation)
            graph.edges.append(reg.PoseGraphEdge(a, b, icp.transformation, info,
                                                 uncertain=b != a + 1))
    option = reg.GlobalOptimizationOption(
        max_correspondence_distance=settings.max_correspondence,
        edge_prune_threshold=settings.edge_prune_threshold, reference_node=reference)
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        reg.global_optimization(graph, reg.GlobalOptimizationLevenbergMarquardt(),
                                reg.GlobalOptimizationConvergenceCriteria(), option)
    ref_inv = np.linalg.inv(np.asarray(graph.nodes[reference].pose))
    return [ref_inv @ np.asarray(n.pose) for n in graph.nodes]


def optimize_track_coherence(boxes_world: np.ndarray, shapes: List[np.ndarray],
                             base_row: Optional[int] = None,
                             base_box: Optional[np.ndarray] = None,
                             settings: TCOSettings = TCOSettings()) -> TCOResult:
    """TCO of one track (module doc).

    Args:
        boxes_world: ``(F, 7)`` world boxes of the track.
        shapes: F arrays ``(N, 3)``, points around each box in its canonical coordinates.
        base_row: the base frame's row; None: the frame with most points.
        base_box: ``(7,)`` world box that replaces row ``base_row`` (a human/GT box).
        settings: :class:`TCOSettings`.

    Raises:
        ValueError: on shape mismatches, NaN/inf input, or a ``base_box`` without row.
    """
    boxes = np.array(boxes_world, np.float64, copy=True).reshape(-1, 7)
    n = len(boxes)
    if len(shapes) != n:
        raise ValueError(f'TCO: {len(shapes)} shapes for {n} boxes')
    if not np.isfinite(boxes).all():
        raise ValueError('TCO: boxes contain NaN or inf')
    shapes = [np.asarray(s, np.float64).reshape(-1, 3) for s in shapes]
    if any(not np.isfinite(s).all() for s in shapes):
        raise ValueError('TCO: shape points contain NaN or inf')
    has_base_box = base_box is not None
    if base_box is not None:
        if base_row is None or not 0 <= base_row < n:
            raise ValueError(f'TCO: base_box needs a base_row in [0, {n}), got {base_row}')
        base_box = np.asarray(base_box, np.float64).reshape(7)
        if not np.isfinite(base_box).all() or (base_box[3:6] <= 0).any():
            raise ValueError('TCO: base_box must be finite with positive sizes')
        shapes[base_row] = rebase_points(shapes[base_row], boxes[base_row], base_box)
        boxes[base_row] = base_box
    nan = np.full(n, np.nan)
    if n == 0:
        return TCOResult(boxes, -1, -1, np.zeros(0, bool), np.zeros(0, bool), nan, nan)
    counts = np.array([len(_inside(s, b[3:6], settings, xy=False))
                       for s, b in zip(shapes, boxes)])
    if base_row is None:
        base_row = int(np.argmax(counts))
    if not 0 <= base_row < n:
        raise ValueError(f'TCO: base_row {base_row} outside [0, {n})')
    given = boxes.copy()                   # the input, with a given base box in its row
    if settings.align_sizes:
        centre_z = boxes[:, 2] + boxes[:, 5] / 2
        boxes[:, 3:6] = boxes[base_row, 3:6]
        boxes[:, 2] = centre_z - boxes[:, 5] / 2
    crops = [_inside(s, b[3:6], settings) for s, b in zip(shapes, boxes)]
    usable = np.array([len(c) > settings.min_points for c in crops])
    rows = np.flatnonzero(usable)
    if len(rows) < 2:
        return TCOResult(given, base_row, -1, usable, np.zeros(n, bool), nan, nan.copy())
    clouds = [_cloud(crops[r], settings) for r in rows]
    ref = (int(np.flatnonzero(rows == base_row)[0]) if usable[base_row]
           else int(np.argmax([len(crops[r]) for r in rows])))
    poses = register_shapes(clouds, ref, settings)
    placed = _place(clouds, poses)
    before, after = _quality(clouds), _quality(placed)
    gate = before - after > 0
    if settings.reference_gate:        # ours: the shape must also come closer to the reference
        gate &= np.array([chamfer(placed[j], clouds[ref]) < chamfer(clouds[j], clouds[ref])
                          for j in range(len(clouds))])
    gate[ref] = True
    anchor = np.eye(4)
    if settings.anchor == 'median' and not has_base_box:
        # where each passing frame's own box puts the object, in the reference's coordinates
        anchor[:3, 3] = np.median([poses[j][:3, 3] for j in np.flatnonzero(gate)], axis=0)
        yaw = circular_median(np.array([math.atan2(poses[j][1, 0], poses[j][0, 0])
                                        for j in np.flatnonzero(gate)]))
        anchor[:3, :3] = _rot_z(float(yaw))
    corr = [np.linalg.inv(p) @ anchor for p in poses]   # the object in each box's coordinates
    shift = np.array([np.linalg.norm(m[:3, 3]) for m in corr])
    dyaw = np.array([math.atan2(m[1, 0], m[0, 0]) for m in corr])
    keep = gate & (shift <= settings.max_translation) & (np.abs(dyaw) <= settings.max_rotation)
    if np.array_equal(anchor, np.eye(4)):
        keep[ref] = False                           # the reference box itself stays
    q_before, q_after, accepted = nan.copy(), nan.copy(), np.zeros(n, bool)
    q_before[rows], q_after[rows], accepted[rows] = before, after, keep
    for j in np.flatnonzero(keep):
        r = rows[j]
        boxes[r, :3] += _rot_z(boxes[r, 6]) @ corr[j][:3, 3]   # bottom z moves with the centre
        boxes[r, 6] = (boxes[r, 6] + dyaw[j] + math.pi) % (2 * math.pi) - math.pi
    return TCOResult(boxes, base_row, int(rows[ref]), usable, accepted, q_before, q_after)
