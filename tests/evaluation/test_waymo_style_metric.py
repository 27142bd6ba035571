import numpy as np
import pytest
import torch
from mmdet3d.registry import METRICS
from mmdet3d.structures import LiDARInstance3DBoxes


def sample(seq, frame, pred_boxes, scores, gt_boxes, points):
    return dict(sequence_name=seq, frame_idx=frame,
                pred_instances_3d=dict(bboxes_3d=LiDARInstance3DBoxes(torch.tensor(pred_boxes)),
                                       scores_3d=torch.tensor(scores),
                                       labels_3d=torch.zeros(len(scores), dtype=torch.long)),
                eval_ann_info=dict(gt_bboxes_3d=LiDARInstance3DBoxes(torch.tensor(gt_boxes)),
                                   gt_labels_3d=np.zeros(len(gt_boxes), np.int64),
                                   num_lidar_pts=np.asarray(points)))


def test_metric_through_registry():
    metric = METRICS.build(dict(type='WaymoStyleMetric'))
    box = [[0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.3]]
    other = [[20.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0]]
    metric.process({}, [sample('a', 0, box, [0.9], box, [30]),
                        sample('a', 1, other, [0.8], box, [30]),     # miss + FP
                        sample('b', 0, np.zeros((0, 7)), [], box, [3])])  # L2 GT missed
    out = metric.compute_metrics(metric.results)
    # L2: 3 GT, TP 1 at score 0.9 → recall 1/3 with precision 1
    assert out['Car/L2_3D_AP'] == pytest.approx(1 / 3, abs=1e-6)
    assert out['Car/L1_3D_AP'] == pytest.approx(0.5, abs=1e-6)
    assert np.isnan(out['Pedestrian/L2_3D_AP'])
    assert out['Car/T-FN_%'] == pytest.approx(100 * 2 / 3)


def test_metric_no_predictions_at_all():
    metric = METRICS.build(dict(type='WaymoStyleMetric'))
    box = [[0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.3]]
    metric.process({}, [sample('a', 0, np.zeros((0, 7)), [], box, [30])])
    out = metric.compute_metrics(metric.results)
    assert out['Car/T-FN_%'] == pytest.approx(100.0)
