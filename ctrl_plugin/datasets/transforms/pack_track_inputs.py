"""Pack a track sample into tensors, and collate variable-length tracks into a batch.

Batch layout (``collate_tracks``), for B tracks with P_b points and F_b proposals each:

===========================  ===============================================================
``points``                   ``(ΣP, C)`` float32, all tracks' points concatenated
``point_batch``              ``(ΣP,)`` int64 track index of each point (0 … B−1)
``point_offset``             ``(B + 1,)`` int64 prefix sums: track b is
                             ``points[point_offset[b]:point_offset[b + 1]]``
``point_frame``              ``(ΣP,)`` int64
``proposals``                ``(ΣF, 7)``, ``proposal_batch (ΣF,)``, ``proposal_offset
                             (B + 1,)``, ``proposal_frame``, ``proposal_scores``
``cls_target`` …             (training) ``(ΣF,)`` / ``(ΣF, 7)`` when every sample has them
``metas``                    list of B dicts (sequence_name, track_id, label, ref_pose, …)
===========================  ===============================================================
"""
from typing import List

import numpy as np
import torch
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS
from mmengine.registry import FUNCTIONS

TENSOR_KEYS = {'points': torch.float32, 'point_frame': torch.int64,
               'proposals': torch.float32, 'proposal_frame': torch.int64,
               'proposal_scores': torch.float32, 'proposal_source': torch.int64,
               'cls_target': torch.float32, 'reg_target': torch.float32,
               'assigned_iou': torch.float32, 'assigned_gt': torch.int64}
META_KEYS = ('sequence_name', 'track_id', 'label', 'ref_pose', 'sample_idx', 'global_aug',
             'flips', 'point_columns', 'tta_view')


@TRANSFORMS.register_module()
class PackTrackInputs(BaseTransform):
    """Turn the arrays of a sample into tensors: ``{'inputs': {...}, 'metas': {...}}``."""

    def transform(self, results: dict) -> dict:
        """Pack one sample."""
        inputs = {k: torch.as_tensor(np.asarray(results[k]), dtype=dtype)
                  for k, dtype in TENSOR_KEYS.items() if k in results}
        metas = {k: results[k] for k in META_KEYS if k in results}
        return dict(inputs=inputs, metas=metas)


@FUNCTIONS.register_module()
def collate_tracks(batch: List[dict]) -> dict:
    """Concatenate packed track samples (see the module's batch layout)."""
    out = {'metas': [b['metas'] for b in batch]}
    for key, counter in (('points', 'point'), ('proposals', 'proposal')):
        sizes = torch.tensor([len(b['inputs'][key]) for b in batch], dtype=torch.int64)
        out[f'{counter}_offset'] = torch.cat([torch.zeros(1, dtype=torch.int64),
                                              torch.cumsum(sizes, 0)])
        out[f'{counter}_batch'] = torch.repeat_interleave(torch.arange(len(batch)), sizes)
    for key in TENSOR_KEYS:
        if all(key in b['inputs'] for b in batch):
            out[key] = torch.cat([b['inputs'][key] for b in batch])
    return out


@FUNCTIONS.register_module()
def collate_track_views(batch: List[dict]) -> dict:
    """Collate test-time-augmented samples (mmcv ``TestTimeAug`` output: ``{'inputs': [V
    views], 'metas': [V views]}`` per sample) into ``{key: [V per-view batches of
    collate_tracks]}`` — the layout mmengine's ``BaseTTAModel.test_step`` splits per view."""
    if not batch:
        raise ValueError('collate_track_views: empty batch')
    views = len(batch[0]['inputs'])
    if any(len(b['inputs']) != views or len(b['metas']) != views for b in batch):
        raise ValueError('collate_track_views: every sample must have the same number of '
                         'views (inputs and metas)')
    per_view = [collate_tracks([dict(inputs=b['inputs'][v], metas=b['metas'][v])
                                for b in batch]) for v in range(views)]
    return {key: [pv[key] for pv in per_view] for key in per_view[0]}
