"""``FSD``: the fully sparse detector (docs/design.md "FSD") as an mmdet3d 1.x ``Base3DDetector`` —
CTRL's offline base detector when fed past and future frames (``LoadNeighbourFrames``).

Frames and units: points ``(P, C)`` per sample in the **key frame's ego frame** (metres;
columns x, y, z, the point features, and with neighbour frames the signed time in seconds
last); boxes LiDAR ``(x, y, z_bottom, l, w, h, yaw)`` in the same frame. Stages (each a
registered module, docs/design.md "FSD"): range filter and ``tanh`` on ``tanh_dims`` (optionally
a mean down-sampling in ``downsample`` cubes) → voxel backbone (``TrackSparseUNet`` with a
``DynamicScatterVFE`` and the ``SimpleSparseUNet``: the very module the refiner uses, so FSD
checkpoints start refiners) → voxel → point neck (+ offset to the voxel centre) →
``VoteSegHead`` → 0.1 m pre-voxelization → per-class foreground (warm-up by ``FSDWarmupHook``)
→ grouping of voted centres (:func:`~ctrl_plugin.models.task_modules.group_instances`) →
``SparseInstanceRecognition`` → ``SparseClusterHead`` (proposals; rotated BEV NMS,
:func:`~ctrl_plugin.models.task_modules.box_nms.rotated_nms`) → ``GroupCorrectionHead`` on
the points gathered in the enlarged proposals → per-class rotated NMS ranked by the
first-stage score, output score the RoI head's. Every op is plain torch / spconv / numpy,
on CPU and CUDA; every op keeps the samples of a batch apart.
"""
from typing import Dict, List, NamedTuple, Optional, Sequence

import torch
import torch.nn.functional as F
from mmdet3d.models.detectors import Base3DDetector
from mmdet3d.registry import MODELS
from mmdet3d.structures import LiDARInstance3DBoxes
from mmengine.structures import InstanceData

from ...geometry.roi_points import gather_roi_points
from ..heads.group_correction_head import (
    corner_loss,
    decode_roi_deltas,
    encode_roi_deltas,
    roi_flip_target,
)
from ..heads.sparse_cluster_head import Proposals
from ..heads.vote_seg_head import decode_votes
from ..task_modules.box_nms import rotated_nms
from ..task_modules.foreground_selection import foreground_schedule, select_foreground
from ..task_modules.instance_grouping import Clusters, group_instances
from ..task_modules.roi_sampling import assign_rois, sample_rois, soft_cls_target
from ..voxel_encoders.point_ops import pre_voxelize, voxel_to_point

#: FSD's released test settings (docs/design.md "FSD")
DEFAULT_TEST_CFG = dict(score_thr=0.1, nms_thr=0.25, max_num=500, rcnn_nms_thr=0.25)
#: FSD's released training settings (docs/design.md "FSD")
DEFAULT_TRAIN_CFG = dict(score_thr=0.1, max_num=500, topk=(600, 200, 200), enable_after=4000,
                         threshold_buffer=0.3, buffer_iters=8000, pos_iou=(0.45, 0.35, 0.35),
                         num_rois=256, pos_fraction=0.55,
                         cls_pos_neg=((0.8, 0.2), (0.65, 0.15), (0.65, 0.15)),
                         rcnn_cls_weight=1.0, rcnn_reg_weight=2.0, rcnn_corner_weight=1.0,
                         rcnn_flip_weight=1.0,
                         corner_classes=(0,))


class Stage1(NamedTuple):
    """Everything the first stage computed for a batch (pre-voxelized points ``P``, kept
    foreground entries ``M``, clusters ``K``)."""

    points: torch.Tensor        # (P, C) averaged point channels
    batch: torch.Tensor         # (P,) sample of each point
    seg_feats: torch.Tensor     # (P, 67) neck features
    entry_point: torch.Tensor   # (M,) point of each foreground entry
    clusters: Clusters
    point_feats: torch.Tensor   # (M, 128) SIR point features of the entries
    head_out: tuple             # SparseClusterHead output (scores (K, C), codes (K, C, 8))


@MODELS.register_module()
class FSD(Base3DDetector):
    """Fully sparse two-stage detector (see module docstring).

    Args:
        backbone: voxel backbone config (``TrackSparseUNet`` with ``voxel_encoder`` and
            ``unet``, ``out_channels=None``); its ``voxel_size`` / ``point_cloud_range`` are the
            segmentation voxels (FSD Waymo 0.25 × 0.25 × 0.2 m, x, y ±80 m, z −2…4 m).
        seg_head: ``VoteSegHead`` config (``in_channels`` = backbone channels + 3).
        sir: ``SparseInstanceRecognition`` config.
        cluster_head: ``SparseClusterHead`` config.
        roi_head: ``GroupCorrectionHead`` config; None: the proposals are the output.
        num_classes: foreground classes (Car, Pedestrian, Cyclist).
        tanh_dims: point columns squashed by ``tanh`` (Waymo intensity, elongation: (3, 4)).
        downsample: cube size (metres) of a mean down-sampling of the raw points before
            everything (FSD multi-frame 0.05; None: off).
        pre_voxel_size: cube size (metres) of the pre-voxelization after segmentation (0.1).
        score_thresholds: per-class foreground thresholds on the sigmoid scores
            (0.30, 0.25, 0.25).
        cluster_voxel_sizes: per-class voxels of the voted centres (x, y, z metres).
        cluster_distances: per-class BEV link distance (metres, strict).
        cluster_min_points: entries a cluster voxel needs to be kept (2).
        roi_extra: RoI enlargement per dimension (metres, total; 0.5).
        roi_max_points: points per RoI (256); roi_max_pairs: pairs per sample (50 000).
        train_cfg: overrides of :data:`DEFAULT_TRAIN_CFG` (warm-up ``topk`` and iterations,
            proposals, RoI sampling, loss weights, ``corner_classes``).
        test_cfg: overrides of :data:`DEFAULT_TEST_CFG`.
        data_preprocessor: default ``Det3DDataPreprocessor`` without voxelization.
    """

    def __init__(self, *, backbone: dict, seg_head: dict, sir: dict, cluster_head: dict,
                 roi_head: Optional[dict] = None, num_classes: int = 3,
                 tanh_dims: Sequence[int] = (), downsample: Optional[float] = None,
                 pre_voxel_size: float = 0.1,
                 score_thresholds: Sequence[float] = (0.3, 0.25, 0.25),
                 cluster_voxel_sizes: Sequence[Sequence[float]] = ((0.3, 0.3, 6.0),
                                                                   (0.05, 0.05, 6.0),
                                                                   (0.2, 0.2, 6.0)),
                 cluster_distances: Sequence[float] = (0.6, 0.1, 0.4),
                 cluster_min_points: int = 2, roi_extra: Sequence[float] = (0.5, 0.5, 0.5),
                 roi_max_points: int = 256, roi_max_pairs: int = 50000,
                 train_cfg: Optional[dict] = None, test_cfg: Optional[dict] = None,
                 data_preprocessor: Optional[dict] = None, init_cfg=None) -> None:
        cfg = data_preprocessor or dict(type='Det3DDataPreprocessor', voxel=False)
        super().__init__(data_preprocessor=MODELS.build(cfg) if isinstance(cfg, dict) else cfg,
                         init_cfg=init_cfg)
        for name, value in (('score_thresholds', score_thresholds),
                            ('cluster_voxel_sizes', cluster_voxel_sizes),
                            ('cluster_distances', cluster_distances)):
            if len(value) != num_classes:
                raise ValueError(f'FSD: {name} needs one value per class ({num_classes}), '
                                 f'got {list(value)}')
        self.backbone = MODELS.build(dict(backbone, out_channels=None))
        self.seg_head = MODELS.build(dict(seg_head, num_classes=num_classes))
        self.sir = MODELS.build(sir)
        self.cluster_head = MODELS.build(dict(cluster_head, num_classes=num_classes))
        self.roi_head = MODELS.build(roi_head) if roi_head is not None else None
        self.num_classes = num_classes
        self.voxel_size = list(self.backbone.voxel_size)
        self.point_cloud_range = list(self.backbone.point_cloud_range)
        self.tanh_dims = list(tanh_dims)
        self.downsample = downsample
        self.pre_voxel_size = float(pre_voxel_size)
        self.score_thresholds = tuple(float(t) for t in score_thresholds)
        self.cluster_voxel_sizes = [list(s) for s in cluster_voxel_sizes]
        self.cluster_distances = [float(d) for d in cluster_distances]
        self.cluster_min_points = int(cluster_min_points)
        self.roi_extra = tuple(float(e) for e in roi_extra)
        self.roi_max_points, self.roi_max_pairs = int(roi_max_points), int(roi_max_pairs)
        unknown = set(train_cfg or {}) - set(DEFAULT_TRAIN_CFG)
        unknown |= set(test_cfg or {}) - set(DEFAULT_TEST_CFG)
        if unknown:
            raise ValueError(f'FSD: unknown train_cfg/test_cfg keys {sorted(unknown)}')
        self.train_cfg = dict(DEFAULT_TRAIN_CFG, **(train_cfg or {}))
        self.test_cfg = dict(DEFAULT_TEST_CFG, **(test_cfg or {}))
        self.fsd_iteration: Optional[int] = None  # set by FSDWarmupHook while training

    # ------------------------------------------------------------------ first stage
    def _points(self, points: List[torch.Tensor]):
        """Concatenate, range-filter, squash and (optionally) down-sample the samples."""
        for i, p in enumerate(points):
            if not torch.isfinite(p).all():
                raise ValueError(f'FSD: sample {i} of the batch has non-finite point values')
        pts = torch.cat(points)
        batch = torch.cat([torch.full((len(p),), i, dtype=torch.int64, device=pts.device)
                           for i, p in enumerate(points)])
        lo = pts.new_tensor(self.point_cloud_range[:3])
        hi = pts.new_tensor(self.point_cloud_range[3:])
        inside = ((pts[:, :3] >= lo) & (pts[:, :3] < hi)).all(dim=1)
        pts, batch = pts[inside], batch[inside]
        if self.tanh_dims:
            pts = pts.clone()
            pts[:, self.tanh_dims] = torch.tanh(pts[:, self.tanh_dims])
        if self.downsample:
            down = pre_voxelize(pts[:, :3], batch, dict(p=pts), self.downsample,
                                self.point_cloud_range)
            pts, batch = down.tensors['p'], down.batch
        return pts, batch

    def _segment(self, points: List[torch.Tensor]):
        """Voxel backbone, neck and segmentation head on the filtered points."""
        pts, batch = self._points(points)
        vox = self.backbone.forward_voxels(pts, batch, len(points))
        keep = vox.point_voxel >= 0
        feats = voxel_to_point(vox.features, vox.coords, vox.point_voxel, pts[:, :3],
                               self.voxel_size, self.point_cloud_range)
        pts, batch = pts[keep], batch[keep]
        return pts, batch, feats, self.seg_head(feats)

    def _first_stage(self, pts, batch, feats, seg, num_samples: int) -> Stage1:
        """Pre-voxelization, foreground, grouping, SIR and the cluster head."""
        pre = pre_voxelize(pts[:, :3], batch, dict(points=pts, logits=seg.logits,
                                                   votes=seg.votes, feats=feats),
                           self.pre_voxel_size, self.point_cloud_range)
        t = pre.tensors
        cfg = self.train_cfg
        it = self.fsd_iteration if self.training else None
        schedule = foreground_schedule(it, self.score_thresholds, cfg['enable_after'],
                                       cfg['threshold_buffer'], cfg['buffer_iters'])
        mask = select_foreground(t['logits'].detach().sigmoid(), pre.batch, num_samples,
                                 schedule, cfg['topk'])
        point, label = torch.nonzero(mask, as_tuple=True)
        cols = (3 * label)[:, None] + torch.arange(3, device=label.device)
        voted = (t['points'][point, :3] + decode_votes(t['votes'][point[:, None], cols])
                 ).detach()
        clusters = group_instances(voted, pre.batch[point], label, self.cluster_voxel_sizes,
                                   self.cluster_distances, self.point_cloud_range,
                                   self.cluster_min_points)
        point = point[clusters.entry]
        f_cluster = t['points'][point, :3] - clusters.centres[clusters.cluster]
        sir_in = torch.cat([t[k].index_select(0, point) for k in ('logits', 'votes', 'feats')], 1)
        sir = self.sir(t['points'][point], sir_in, f_cluster, clusters.cluster, clusters.num)
        head_out = self.cluster_head(sir.cluster_feats)
        return Stage1(t['points'], pre.batch, t['feats'], point, clusters, sir.point_feats,
                      head_out)

    def _proposals(self, s1: Stage1, num_samples: int, training: bool) -> List[Proposals]:
        cfg = self.train_cfg if training else self.test_cfg
        return self.cluster_head.get_proposals(
            s1.head_out, s1.clusters.centres, s1.clusters.batch, num_samples, cfg['score_thr'],
            None if training else cfg['nms_thr'], cfg['max_num'])

    # ------------------------------------------------------------------ second stage
    def _roi_points(self, s1: Stage1):
        """Background points (zero SIR features) then the foreground entries:
        coordinates ``(Q, C)``, samples ``(Q,)``, features ``(Q, 128 + 67)``."""
        fg = torch.zeros(len(s1.points), dtype=torch.bool, device=s1.points.device)
        fg[s1.entry_point] = True
        bg = torch.nonzero(~fg).flatten()
        zero = s1.point_feats.new_zeros((len(bg), s1.point_feats.shape[1]))
        pts = torch.cat([s1.points[bg], s1.points[s1.entry_point]])
        batch = torch.cat([s1.batch[bg], s1.batch[s1.entry_point]])
        seg = s1.seg_feats
        feats = torch.cat([torch.cat([zero, seg.index_select(0, bg)], 1),
                           torch.cat([s1.point_feats, seg.index_select(0, s1.entry_point)], 1)])
        return pts, batch, feats

    def _run_roi_head(self, s1: Stage1, rois: torch.Tensor, roi_batch: torch.Tensor):
        pts, batch, feats = self._roi_points(s1)
        pairs = gather_roi_points(pts[:, :3], batch, rois, roi_batch, self.roi_extra,
                                  self.roi_max_points, self.roi_max_pairs)
        return self.roi_head(pts, feats, rois, pairs)

    # ------------------------------------------------------------------ mmdet3d API
    def extract_feat(self, batch_inputs_dict: dict):
        """First-stage outputs of the batch (:class:`Stage1`)."""
        points = batch_inputs_dict['points']
        pts, batch, feats, seg = self._segment(points)
        return self._first_stage(pts, batch, feats, seg, len(points))

    def _forward(self, batch_inputs_dict: dict, batch_data_samples=None):
        """Cluster head outputs (scores, codes) — the tensor mode of mmengine."""
        return self.extract_feat(batch_inputs_dict).head_out

    def loss(self, batch_inputs_dict: dict, batch_data_samples) -> Dict[str, torch.Tensor]:
        """Segmentation, cluster-head and RoI-head losses (docs/design.md "FSD")."""
        points = batch_inputs_dict['points']
        gt_boxes = [ds.gt_instances_3d.bboxes_3d.tensor[:, :7].to(points[0])
                    for ds in batch_data_samples]
        gt_labels = [ds.gt_instances_3d.labels_3d.to(points[0].device)
                     for ds in batch_data_samples]
        pts, batch, feats, seg = self._segment(points)
        losses = self.seg_head.loss(seg, self.seg_head.get_targets(pts[:, :3], batch,
                                                                   gt_boxes, gt_labels))
        s1 = self._first_stage(pts, batch, feats, seg, len(points))
        targets = self.cluster_head.get_targets(s1.clusters.centres, s1.clusters.batch,
                                                gt_boxes, gt_labels)
        losses.update(self.cluster_head.loss(s1.head_out, targets))
        if self.roi_head is not None:
            losses.update(self._roi_loss(s1, gt_boxes, gt_labels, len(points)))
        return losses

    def _roi_loss(self, s1: Stage1, gt_boxes, gt_labels, num_samples: int) -> dict:
        cfg = self.train_cfg
        rois, roi_batch, labels, iou, gt, positive = [], [], [], [], [], []
        for b, prop in enumerate(self._proposals(s1, num_samples, training=True)):
            if not len(prop.boxes):
                continue
            a = assign_rois(prop.boxes, prop.labels, gt_boxes[b], gt_labels[b], cfg['pos_iou'])
            keep = sample_rois(a, cfg['num_rois'], cfg['pos_fraction'])
            rois.append(prop.boxes[keep])
            roi_batch.append(torch.full((len(keep),), b, dtype=torch.int64,
                                        device=keep.device))
            labels.append(prop.labels[keep])
            iou.append(a.max_iou[keep])
            positive.append(a.positive[keep])
            g = gt_boxes[b][a.gt_idx[keep].clamp(min=0)] if len(gt_boxes[b]) else \
                prop.boxes[keep]
            gt.append(g)
        zero = sum(p.sum() for p in self.roi_head.parameters()) * 0.0
        if not rois:
            empty = dict(loss_rcnn_cls=zero, loss_rcnn_bbox=zero, loss_rcnn_corner=zero)
            if self.roi_head.flip is not None:
                empty['loss_rcnn_flip'] = zero
            return empty
        rois, roi_batch, labels = torch.cat(rois), torch.cat(roi_batch), torch.cat(labels)
        iou, positive, gt = torch.cat(iou), torch.cat(positive), torch.cat(gt)
        out = self._run_roi_head(s1, rois, roi_batch)
        target = soft_cls_target(iou, positive, labels, cfg['cls_pos_neg'])
        weight = out.non_empty.to(out.cls)
        bce = F.binary_cross_entropy_with_logits(out.cls, target, reduction='none')
        losses = dict(loss_rcnn_cls=cfg['rcnn_cls_weight'] * (bce * weight).sum()
                      / max(len(rois), 1))
        pos = positive & out.non_empty
        if pos.any():
            delta = encode_roi_deltas(gt[pos], rois[pos])
            losses['loss_rcnn_bbox'] = cfg['rcnn_reg_weight'] * (
                out.reg[pos] - delta).abs().sum() / int(pos.sum())
            car = pos & torch.isin(labels, labels.new_tensor(list(cfg['corner_classes'])))
            if car.any():
                pred = decode_roi_deltas(out.reg[car], rois[car])
                losses['loss_rcnn_corner'] = cfg['rcnn_corner_weight'] * corner_loss(
                    pred, gt[car]).mean()
            else:
                losses['loss_rcnn_corner'] = out.reg.sum() * 0.0
        else:
            losses['loss_rcnn_bbox'] = out.reg.sum() * 0.0
            losses['loss_rcnn_corner'] = out.reg.sum() * 0.0
        if out.flip is not None:
            losses['loss_rcnn_flip'] = cfg['rcnn_flip_weight'] * (
                F.binary_cross_entropy_with_logits(
                    out.flip[pos], roi_flip_target(gt[pos], rois[pos]).to(out.flip))
                if pos.any() else out.flip.sum() * 0.0)
        return losses

    @torch.no_grad()
    def predict(self, batch_inputs_dict: dict, batch_data_samples, **kwargs):
        """``Det3DDataSample``s with ``pred_instances_3d`` (``LiDARInstance3DBoxes`` in the
        key frame's ego frame, ``scores_3d``, ``labels_3d``)."""
        points = batch_inputs_dict['points']
        s1 = self.extract_feat(batch_inputs_dict)
        props = self._proposals(s1, len(points), training=False)
        results = self._refine(s1, props) if self.roi_head is not None else props
        out = []
        for r, ds in zip(results, batch_data_samples):
            inst = InstanceData()
            box_type = ds.metainfo.get('box_type_3d', LiDARInstance3DBoxes)
            inst.bboxes_3d = box_type(r.boxes.cpu(), box_dim=7)
            inst.scores_3d = r.scores.cpu()
            inst.labels_3d = r.labels.cpu()
            out.append(inst)
        return self.add_pred_to_datasample(batch_data_samples, out)

    def _refine(self, s1: Stage1, props: List[Proposals]) -> List[Proposals]:
        """Second stage of the batch (one RoI-head pass over every sample's proposals):
        refined boxes per sample, NMS ranked by the first-stage score."""
        rois = torch.cat([p.boxes for p in props])
        roi_batch = torch.cat([torch.full((len(p.boxes),), b, dtype=torch.int64,
                                          device=rois.device) for b, p in enumerate(props)])
        if not len(rois):
            return props
        out = self._run_roi_head(s1, rois, roi_batch)
        scores, labels = torch.cat([p.scores for p in props]), torch.cat([p.labels for p in props])
        result = []
        for b in range(len(props)):
            keep = torch.nonzero((roi_batch == b) & out.non_empty).flatten()
            flip = out.flip[keep] > 0 if out.flip is not None else None
            boxes = decode_roi_deltas(out.reg[keep], rois[keep], flip)
            idx = rotated_nms(boxes, scores[keep], float(self.test_cfg['rcnn_nms_thr']),
                              labels[keep])[:self.test_cfg['max_num']]
            result.append(Proposals(boxes[idx], out.cls[keep][idx].sigmoid(),
                                    labels[keep][idx]))
        return result
