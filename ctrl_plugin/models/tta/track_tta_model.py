"""TrackTTAModel: merge the refiner's predictions over test-time views of each track."""
from typing import List, Sequence, Union

import numpy as np
import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes
from mmengine.model import BaseTTAModel
from mmengine.structures import InstanceData
from torch import nn

from ...geometry import transform_boxes
from ...utils.arrays import to_numpy
from .merge_views import merge_views


@MODELS.register_module()
class TrackTTAModel(BaseTTAModel):
    """Track TTA (paper §3.4): the wrapped refiner runs once per view of every track (views
    from ``TrackTTAView`` transforms inside ``TestTimeAug``, collated by
    ``collate_track_views``); the refiner maps each view's boxes back to the track's reference
    pose, and :func:`~ctrl_plugin.models.tta.merge_views.merge_views` merges them per time
    step (score-weighted centre and size, circular-median heading, mean score).

    ``tools/test.py CONFIG CKPT --tta`` builds it from ``cfg.tta_model`` with the config's
    ``model`` as ``module`` and ``cfg.tta_pipeline`` as the test pipeline, as mmdet3d does.

    Args:
        module: the refiner (config dict, built from mmdet3d's ``MODELS``, or a module).
        data_preprocessor: passed to the module's config when given.

    Checkpoints of the plain refiner load as they are: keys without the ``module.`` prefix
    are given it.
    """

    def __init__(self, module: Union[dict, nn.Module], data_preprocessor=None) -> None:
        if isinstance(module, dict):
            module = dict(module)
            if data_preprocessor is not None:
                module['data_preprocessor'] = data_preprocessor
            module = MODELS.build(module)
        super().__init__(module=module)
        self._register_load_state_dict_pre_hook(self._prefix_plain_keys)

    @staticmethod
    def _prefix_plain_keys(state_dict, prefix, *args) -> None:
        """A refiner checkpoint's ``backbone.…`` keys become ``module.backbone.…``, and so do
        their version metadata (spconv layers convert weights saved without it: mmdet3d's
        spconv loader would transpose them)."""
        plain = [k for k in state_dict
                 if k.startswith(prefix) and not k.startswith(prefix + 'module.')]
        if not plain:
            return
        for key in plain:
            state_dict[prefix + 'module.' + key[len(prefix):]] = state_dict.pop(key)
        meta = getattr(state_dict, '_metadata', None)
        if meta is not None:
            root = prefix[:-1]
            for key in list(meta):
                if key == root or key.startswith(prefix):
                    rest = key[len(prefix):] if key != root else ''
                    new = prefix + 'module' + ('.' + rest if rest else '')
                    meta.setdefault(new, meta[key])

    def merge_preds(self, data_samples_list: List[Sequence[Det3DDataSample]]
                    ) -> List[Det3DDataSample]:
        """One merged sample per track from its V view samples (same proposals in each)."""
        return [self._merge_track(views) for views in data_samples_list]

    @staticmethod
    def _merge_track(views: Sequence[Det3DDataSample]) -> Det3DDataSample:
        first = views[0]
        frames = to_numpy(first.pred_instances_3d.frame_idx)
        for v in views[1:]:
            if not np.array_equal(to_numpy(v.pred_instances_3d.frame_idx), frames):
                raise ValueError(f'TrackTTAModel: track {first.metainfo.get("track_id")!r}: '
                                 'the views have different proposals')
        boxes = np.stack([to_numpy(v.pred_instances_3d.bboxes_3d.tensor).astype(np.float64)
                          for v in views])
        scores = np.stack([to_numpy(v.pred_instances_3d.scores_3d).astype(np.float64)
                           for v in views])
        merged = merge_views(boxes, scores)
        meta = {k: v for k, v in first.metainfo.items() if k != 'tta_view'}
        meta['tta_views'] = [v.metainfo.get('tta_view') for v in views]
        inst = InstanceData()
        inst.bboxes_3d = LiDARInstance3DBoxes(torch.from_numpy(merged.boxes).float(),
                                              box_dim=7, origin=(0.5, 0.5, 0.0))
        inst.scores_3d = torch.from_numpy(merged.scores).float()
        inst.labels_3d = first.pred_instances_3d.labels_3d.clone()
        inst.frame_idx = first.pred_instances_3d.frame_idx.clone()
        for key in ('source', 'proposal_scores'):  # the same proposals in every view
            if key in first.pred_instances_3d:
                inst[key] = first.pred_instances_3d[key].clone()
        if 'ref_pose' in meta:
            inst.boxes_world = (transform_boxes(merged.boxes, np.asarray(meta['ref_pose']))
                                if len(frames) else np.zeros((0, 7)))
        out = Det3DDataSample(metainfo=meta)
        out.pred_instances_3d = inst
        return out
