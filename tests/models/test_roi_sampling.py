"""FSD second-stage targets: class-aware assignment with low-quality matches, the piecewise
negative sampler (fractions, shortfall, all when few), soft classification targets."""
import torch

from ctrl_plugin.models.task_modules import assign_rois, sample_rois, soft_cls_target
from ctrl_plugin.models.task_modules.roi_sampling import RoIAssignment

CAR = [0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0]


def test_assignment_is_per_class_with_low_quality_matches():
    gt = torch.tensor([CAR, [20.0, 0, 0, 0.8, 0.8, 1.8, 0]])
    gt_labels = torch.tensor([0, 1])
    rois = torch.tensor([CAR, [1.0, 0, 0, 4, 2, 1.5, 0], [20.3, 0, 0, 0.8, 0.8, 1.8, 0],
                         [20.0, 0, 0, 0.8, 0.8, 1.8, 0]])
    labels = torch.tensor([0, 0, 1, 2])  # the last one is predicted as a cyclist
    a = assign_rois(rois, labels, gt, gt_labels)
    assert a.gt_idx.tolist() == [0, 0, 1, -1]
    assert torch.allclose(a.max_iou[:2], torch.tensor([1.0, 0.6]))
    assert a.positive.tolist() == [True, True, True, False]  # ped IoU ~0.45 >= 0.35
    # low quality: a RoI below the threshold is still the best match of its GT
    far = assign_rois(torch.tensor([[2.5, 0, 0, 4, 2, 1.5, 0]]), torch.tensor([0]),
                      gt[:1], gt_labels[:1])
    assert far.positive.tolist() == [True] and 0 < far.max_iou.item() < 0.45


def test_sampler_fractions_shortfall_and_small_sets():
    g = torch.Generator().manual_seed(0)
    iou = torch.cat([torch.full((300,), 0.7), torch.full((100,), 0.3), torch.full((500,), 0.05)])
    a = RoIAssignment(iou, torch.zeros(900, dtype=torch.int64), iou >= 0.45)
    idx = sample_rois(a, 256, 0.55, generator=g)
    assert len(idx) == 256 and len(set(idx.tolist())) == 256
    assert int(a.positive[idx].sum()) == 140  # ≤ 55 % positives
    neg = iou[idx][~a.positive[idx]]
    assert int(((neg >= 0.1) & (neg < 0.55)).sum()) == 93 and int((neg < 0.1).sum()) == 23
    # too few hard negatives: the shortfall goes to the next piece
    few = RoIAssignment(torch.cat([torch.full((10,), 0.3), torch.full((500,), 0.05)]),
                        torch.zeros(510, dtype=torch.int64), torch.zeros(510, dtype=torch.bool))
    idx = sample_rois(few, 256, 0.55, generator=g)
    assert len(idx) == 256 and int((few.max_iou[idx] >= 0.1).sum()) == 10
    # fewer negatives than requested: all of them, no duplicates
    small = RoIAssignment(torch.tensor([0.9, 0.3, 0.0]), torch.zeros(3, dtype=torch.int64),
                          torch.tensor([True, False, False]))
    assert sorted(sample_rois(small, 256, 0.55).tolist()) == [0, 1, 2]


def test_soft_classification_target():
    iou = torch.tensor([0.9, 0.5, 0.1, 0.6, 0.4])
    pos = torch.tensor([True, True, True, True, False])
    labels = torch.tensor([0, 0, 0, 1, 0])
    t = soft_cls_target(iou, pos, labels)
    torch.testing.assert_close(t, torch.tensor([1.0, 0.5, 0.0, 0.9, 0.0]))
