"""TrackRefiner: the track-centric refiner as an mmdet3d detector (``loss`` / ``predict``)."""
from typing import Dict, List, Optional
from typing import Sequence as Seq

import numpy as np
import torch
from mmdet3d.models.detectors import Base3DDetector
from mmdet3d.registry import MODELS

from ...geometry import transform_boxes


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
        data_preprocessor: default ``TrackDataPreprocessor``.
    """

    def __init__(self, *, backbone: dict, head: dict,
                 feature_columns: Optional[Seq[int]] = None,
                 data_preprocessor: Optional[dict] = None, init_cfg=None) -> None:
        cfg = data_preprocessor or dict(type='TrackDataPreprocessor')
        # built here from mmdet3d's registry: outside a Runner no default scope is set
        super().__init__(data_preprocessor=MODELS.build(cfg) if isinstance(cfg, dict) else cfg,
                         init_cfg=init_cfg)
        self.backbone = MODELS.build(backbone)
        head = dict(head, in_channels=self.backbone.out_channels)
        self.head = MODELS.build(head)
        self.feature_columns = None if feature_columns is None else list(feature_columns)

    def extract_feat(self, inputs: Dict[str, torch.Tensor]) -> torch.Tensor:
        """Per-point backbone features ``(ΣP, C)``."""
        pts = inputs['points']
        feats = pts if self.feature_columns is None else pts[:, self.feature_columns]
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

    def predict(self, inputs: Dict[str, torch.Tensor], data_samples=None) -> List[dict]:
        """Per track: refined ``boxes`` (reference pose) and ``boxes_world``, ``scores``,
        ``frames``, ``track_id``, ``label``, ``sequence_name`` (numpy).

        ``TrackRefineMetric(out_dir=...)`` gathers them into one TrackSet per sequence, and
        :func:`~ctrl_plugin.structures.trackset_to_det3d_samples` turns a TrackSet into one
        ``Det3DDataSample`` per frame (boxes back in each frame's ego frame)."""
        out = self._forward(inputs)
        boxes, scores = self.head.decode(out, inputs['proposals'])
        offsets = inputs['proposal_offset'].tolist()
        frames = inputs['proposal_frame']
        results = []
        for b, meta in enumerate(data_samples or [{}] * (len(offsets) - 1)):
            s, e = offsets[b], offsets[b + 1]
            bx = boxes[s:e].detach().cpu().numpy().astype(np.float64)
            res = dict(boxes=bx, scores=scores[s:e].detach().cpu().numpy(),
                       frames=frames[s:e].cpu().numpy(), track_id=meta.get('track_id'),
                       label=meta.get('label'), sequence_name=meta.get('sequence_name'))
            if 'ref_pose' in meta and len(bx):
                res['boxes_world'] = transform_boxes(bx, np.asarray(meta['ref_pose']))
            results.append(res)
        return results
