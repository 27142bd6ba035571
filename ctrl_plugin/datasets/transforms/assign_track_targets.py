"""Label assignment as a pipeline step (training only): targets per proposal."""
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TASK_UTILS, TRANSFORMS


@TRANSFORMS.register_module()
class AssignTrackTargets(BaseTransform):
    """Run an assigner (``TASK_UTILS``, default ``TrackCentricAssigner``) on the sample's
    proposals and GT (after augmentation, both in the same frame) and add
    ``cls_target (F,)``, ``reg_target (F, 7)``, ``assigned_iou (F,)``, ``assigned_gt (F,)``.
    Samples without GT (test mode) pass through unchanged.

    Args:
        assigner: config dict of the assigner.
    """

    def __init__(self, *, assigner: dict = None) -> None:
        self.assigner_cfg = dict(assigner or dict(type='TrackCentricAssigner'))
        self.assigner = TASK_UTILS.build(self.assigner_cfg)

    def transform(self, results: dict) -> dict:
        """Add the targets."""
        if 'gt_boxes' not in results:
            return results
        res = self.assigner.assign(label=results['label'],
                                   proposal_frame=results['proposal_frame'],
                                   proposals=results['proposals'],
                                   gt_frame=results['gt_frame'], gt_boxes=results['gt_boxes'],
                                   gt_track=results['gt_track'],
                                   gt_labels=results['gt_labels'])
        results.update(cls_target=res.cls_target, reg_target=res.reg_target,
                       assigned_iou=res.iou, assigned_gt=res.gt_index)
        return results
