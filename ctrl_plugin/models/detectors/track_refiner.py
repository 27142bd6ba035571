"""TrackRefiner: the track-centric refiner as an mmdet3d detector (``loss`` / ``predict``)."""
from typing import Dict, List, Optional
from typing import Sequence as Seq

import numpy as np
import torch
from mmdet3d.models.detectors import Base3DDetector
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes
from mmengine.structures import InstanceData

from ...geometry import transform_boxes
from ...geometry.tta_views import invert_view_chain


@MODELS.register_module()
class TrackRefiner(Base3DDetector):
    """Backbone (per-point features of whole tracks) + head (per-proposal refinement).

    One forward pass handles every proposal of every track of the batch (MIMO). Inputs are
    the batch layout of :func:`~ctrl_plugin.datasets.transforms.collate_tracks`.

    Args:
        backbone: config of e.g. :class:`~ctrl_plugin.models.backbones.TrackSparseUNet`
            (``in_channels`` must match ``feature_columns``).
        head: config of :class:`~ctrl_plugin.models.heads.TrackRefineHead` (its
            ``in_channels`` is set to the backbone's ``out_channels``).
        feature_columns: indices of the point columns fed to the backbone (default: all).
            Track databases hold the sequence's point columns plus ``time_enc`` last:
            synthetic ``x, y, z, intensity, ring, time_enc`` (6), Waymo ``x, y, z, intensity,
            elongation, mask_index, time_enc`` (7: the Waymo configs take ``[0, 1, 2, 3, 4,
            6]``).
        tanh_columns: point columns squashed by ``tanh`` before they are fed (Waymo's
            unbounded intensity and elongation, as FSD does); indices of the database
            columns, applied before ``feature_columns`` picks.
        score_fusion: weight ``w`` of the refiner's own score in the output score
            ``s_refined^w · s_proposal^(1 − w)`` (1: the refiner's score alone, the paper;
            below 1 keeps part of the proposal's score, e.g. when the proposals come from a
            rescoring baseline).
        data_preprocessor: default ``TrackDataPreprocessor``.
    """

    def __init__(self, *, backbone: dict, head: dict,
                 feature_columns: Optional[Seq[int]] = None,
                 tanh_columns: Optional[Seq[int]] = None, score_fusion: float = 1.0,
                 data_preprocessor: Optional[dict] = None, init_cfg=None) -> None:
        cfg = data_preprocessor or dict(type='TrackDataPreprocessor')
        # built here from mmdet3d's registry: outside a Runner no default scope is set
        super().__init__(data_preprocessor=MODELS.build(cfg) if isinstance(cfg, dict) else cfg,
                         init_cfg=init_cfg)
        self.backbone = MODELS.build(backbone)
        head = dict(head, in_channels=self.backbone.out_channels)
        self.head = MODELS.build(head)
        self.feature_columns = None if feature_columns is None else list(feature_columns)
        self.tanh_columns = list(tanh_columns or [])
        if not 0.0 <= score_fusion <= 1.0:
            raise ValueError(f'TrackRefiner: score_fusion must be in [0, 1], got {score_fusion}')
        self.score_fusion = float(score_fusion)

    def extract_feat(self, inputs: Dict[str, torch.Tensor]) -> torch.Tensor:
        """Per-point backbone features ``(ΣP, C)``."""
        pts = inputs['points']
        width = getattr(self.backbone, 'in_channels', None)
        cols = self.feature_columns
        fed = pts.shape[1] if cols is None else len(cols)
        if max((cols or []) + self.tanh_columns, default=-1) >= pts.shape[1] or (
                width is not None and fed != width):
            raise ValueError(
                f'TrackRefiner: the points have {pts.shape[1]} columns; the model reads '
                f'columns {cols if cols is not None else "all"} into a backbone with '
                f'in_channels={width}. Set model.feature_columns (and the backbone\'s '
                'in_channels) to match the track database\'s point_columns')
        feats = pts
        if self.tanh_columns:
            feats = pts.clone()
            feats[:, self.tanh_columns] = torch.tanh(feats[:, self.tanh_columns])
        feats = feats if cols is None else feats[:, cols]
        batch_size = int(inputs['point_offset'].numel() - 1)
        return self.backbone(pts[:, :3], feats, inputs['point_batch'], batch_size)

    def _forward(self, inputs: Dict[str, torch.Tensor], data_samples=None) -> dict:
        point_feats = self.extract_feat(inputs)
        return self.head(point_feats, inputs['points'][:, :3], inputs['point_batch'],
                         inputs['point_frame'], inputs['proposals'], inputs['proposal_batch'],
                         inputs['proposal_frame'], inputs['proposal_scores'],
                         inputs.get('proposal_source'))

    def loss(self, inputs: Dict[str, torch.Tensor], data_samples=None) -> dict:
        """Head losses of a batch with targets (``AssignTrackTargets`` in the pipeline)."""
        for key in ('cls_target', 'reg_target', 'assigned_gt'):
            if key not in inputs:
                raise KeyError(f'TrackRefiner.loss: the batch has no {key!r}; add '
                               'AssignTrackTargets to the training pipeline')
        out = self._forward(inputs)
        return self.head.loss(out, inputs['proposals'], inputs['cls_target'],
                              inputs['reg_target'], inputs['assigned_gt'])

    def predict(self, inputs: Dict[str, torch.Tensor],
                data_samples=None) -> List[Det3DDataSample]:
        """One ``Det3DDataSample`` per track of the batch.

        ``pred_instances_3d`` holds one row per proposal: ``bboxes_3d``
        (:class:`LiDARInstance3DBoxes`, refined, in the track's **reference pose**,
        ``(x, y, z_bottom, l, w, h, yaw)``), ``scores_3d``, ``labels_3d``, ``frame_idx`` (int64
        tensor), ``source`` (int64 :class:`~ctrl_plugin.structures.TrackSource` of each
        proposal: observed, filled, extended — where the box came from), ``proposal_scores``
        (the input scores) and, when the track's ``ref_pose`` is known, ``boxes_world`` (numpy
        float64 ``(F, 7)``, world frame). The metainfo carries ``track_id``, ``label``,
        ``sequence_name``, ``ref_pose`` and, for a TTA view (``TrackTTAView`` in the
        pipeline), ``tta_view``: that view's boxes are mapped back to the original reference
        pose here, so every output is in the same frame. mmdet3d's ``DumpResults`` pickles
        these samples;
        ``TrackRefineMetric(out_dir=...)`` gathers them into one TrackSet per sequence, and
        :func:`~ctrl_plugin.structures.trackset_to_det3d_samples` turns a TrackSet into one
        ``Det3DDataSample`` per frame (boxes back in each frame's ego frame)."""
        out = self._forward(inputs)
        boxes, scores = self.head.decode(out, inputs['proposals'])
        if self.score_fusion < 1.0:
            prop = inputs['proposal_scores'].clamp(min=1e-6)
            scores = scores ** self.score_fusion * prop ** (1.0 - self.score_fusion)
        offsets = inputs['proposal_offset'].tolist()
        frames = inputs['proposal_frame']
        sources = inputs.get('proposal_source')
        if sources is None:  # batches without it (older pipelines): every box observed
            sources = torch.zeros_like(frames)
        results = []
        for b, meta in enumerate(data_samples or [{}] * (len(offsets) - 1)):
            s, e = offsets[b], offsets[b + 1]
            bx = boxes[s:e].detach().cpu().to(torch.float64)
            if meta.get('tta_view'):  # a TTA view: back to the reference pose
                bx = torch.from_numpy(invert_view_chain(bx.numpy(), meta['tta_view']))
            label = meta.get('label')
            inst = InstanceData()
            inst.bboxes_3d = LiDARInstance3DBoxes(bx.float(), box_dim=7, origin=(0.5, 0.5, 0.0))
            inst.scores_3d = scores[s:e].detach().cpu()
            inst.labels_3d = torch.full((e - s,), -1 if label is None else int(label),
                                        dtype=torch.int64)
            inst.frame_idx = frames[s:e].cpu().long()
            inst.source = sources[s:e].cpu().long()
            inst.proposal_scores = inputs['proposal_scores'][s:e].detach().cpu().float()
            metainfo = dict(track_id=meta.get('track_id'), label=label,
                            sequence_name=meta.get('sequence_name'))
            if meta.get('tta_view'):
                metainfo['tta_view'] = tuple(tuple(v) for v in meta['tta_view'])
            if 'ref_pose' in meta:
                pose = np.asarray(meta['ref_pose'], np.float64)
                metainfo['ref_pose'] = pose
                inst.boxes_world = (transform_boxes(bx.numpy(), pose) if e > s
                                    else np.zeros((0, 7)))
            sample = Det3DDataSample(metainfo=metainfo)
            sample.pred_instances_3d = inst
            results.append(sample)
        return results
