"""SparseClusterHead (FSD's first stage) through the registry: FSD's parameter count, the box
code round trip, assignment by cluster centre in GT boxes per task, losses."""
import math

import pytest
import torch
from mmdet3d.registry import MODELS

from ctrl_plugin.models.heads import decode_cluster_boxes, encode_cluster_boxes


def test_parameter_count_of_fsd():
    head = MODELS.build(dict(type='SparseClusterHead'))
    assert sum(p.numel() for p in head.parameters()) == 3618203  # the released FSD: 3,618,203


def test_box_code_round_trip_for_several_yaws():
    yaw = torch.tensor([0.0, 0.7, -2.9, math.pi / 2])
    boxes = torch.stack([torch.tensor([1.0, -2.0, -0.5, 4.5, 1.9, 1.6, 0.0])] * 4)
    boxes[:, 6] = yaw
    centres = torch.tensor([[0.8, -2.1, 0.3]] * 4)
    codes = encode_cluster_boxes(boxes, centres)
    assert codes.shape == (4, 8)
    torch.testing.assert_close(decode_cluster_boxes(codes, centres), boxes)


def test_assignment_per_task_and_losses():
    torch.manual_seed(0)
    head = MODELS.build(dict(type='SparseClusterHead', in_channels=16, shared_channels=(32,),
                             head_channels=8))
    centres = torch.tensor([[0.0, 0.0, 0.5], [10.0, 0.0, 0.5], [0.0, 0.0, 0.5], [30, 0, 0.5]])
    batch = torch.tensor([0, 0, 1, 1])
    car = torch.tensor([[0.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.0]])
    ped = torch.tensor([[10.0, 0.0, 0.0, 0.8, 0.8, 1.8, 0.0]])
    t = head.get_targets(centres, batch, [torch.cat([car, ped]), torch.zeros((0, 7))],
                         [torch.tensor([0, 1]), torch.zeros(0, dtype=torch.int64)])
    assert t.positive.tolist() == [[True, False, False], [False, True, False],
                                   [False, False, False], [False, False, False]]
    torch.testing.assert_close(decode_cluster_boxes(t.codes[[0], 0], centres[[0]]), car)
    out = head(torch.randn(4, 16))
    losses = head.loss(out, t)
    assert set(losses) == {f'loss_{n}.task{k}' for n in ('cls', 'center', 'size', 'rot')
                           for k in range(3)}
    # L1 centre of task 0: one positive, weight 0.5, mean over its 3 values
    expect = 0.5 * (out.codes[0, 0, :3] - t.codes[0, 0, :3]).abs().sum() / 1
    torch.testing.assert_close(losses['loss_center.task0'], expect)
    assert losses['loss_center.task2'].item() == 0.0  # no positive for cyclists
    total = sum(losses.values())
    total.backward()
    assert all(p.grad is not None for p in head.parameters())


def test_proposals_threshold_nms_cap_and_samples():
    from ctrl_plugin.models.heads import ClusterHeadOutput
    head = MODELS.build(dict(type='SparseClusterHead', in_channels=16, shared_channels=(32,),
                             head_channels=8, num_classes=2))
    centres = torch.tensor([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [20.0, 0.0, 0.0],
                            [0.0, 0.0, 0.0]])
    batch = torch.tensor([0, 0, 0, 1])
    car = torch.tensor([0.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.3])
    codes = torch.stack([encode_cluster_boxes(car[None].expand(4, 7), centres)] * 2, 1)
    logit = torch.logit(torch.tensor([[0.9, 0.05], [0.8, 0.05], [0.05, 0.7], [0.6, 0.05]]))
    out = ClusterHeadOutput(logit, codes)
    train = head.get_proposals(out, centres, batch, 2)  # no NMS
    assert train[0].labels.tolist() == [0, 0, 1] and train[1].labels.tolist() == [0]
    test = head.get_proposals(out, centres, batch, 2, nms_thr=0.25)
    assert test[0].scores.tolist() == [torch.tensor(0.9).item(), torch.tensor(0.7).item()]
    torch.testing.assert_close(test[0].boxes[0], car)
    assert len(head.get_proposals(out, centres, batch, 2, max_num=1)[0].boxes) == 2  # per task
    assert len(head.get_proposals(out, centres, batch, 2, score_thr=0.95)[0].boxes) == 0


def test_direction_bins_golden_and_round_trip():
    from ctrl_plugin.models.heads import apply_direction_bins, direction_bins
    off = -math.pi / 4
    yaw = torch.tensor([0.0, math.pi / 2, math.pi, -math.pi / 2, -math.pi / 4, 3.0])
    # bin 0 is [−π/4, 3π/4): 0 and π/2 in it, π and −π/2 in bin 1; −π/4 starts bin 0
    assert direction_bins(yaw, off).tolist() == [0, 0, 1, 1, 0, 1]
    # any regressed yaw on the right axis, either way round, decodes to the GT with its bin
    for turned in (yaw, yaw + math.pi):
        back = apply_direction_bins(turned, direction_bins(yaw, off), off)
        err = torch.remainder(back - yaw + math.pi, 2 * math.pi) - math.pi
        assert err.abs().max() < 1e-5
    assert (apply_direction_bins(yaw + 7.0, torch.ones(6), off).abs() <= math.pi).all()


def test_direction_classifier_branch_loss_and_decoding():
    from ctrl_plugin.models.heads import ClusterHeadOutput
    off = -math.pi / 4
    cfg = dict(type='SparseClusterHead', in_channels=16, shared_channels=(32,),
               head_channels=8, num_classes=1)
    plain = MODELS.build(cfg)
    head = MODELS.build(dict(cfg, use_direction_classifier=True, dir_offset=off))
    extra = sum(p.numel() for p in head.parameters()) - sum(p.numel()
                                                            for p in plain.parameters())
    # the dir branch: 2 Linear without bias, 2 LayerNorms (weight + bias), Linear(8, 2) + bias
    assert extra == 32 * 8 + 8 * 8 + 2 * (8 + 8) + 8 * 2 + 2
    out = head(torch.randn(3, 16))
    assert out.dir_logits.shape == (3, 1, 2) and plain(torch.randn(3, 16)).dir_logits is None
    centres = torch.tensor([[0.0, 0.0, 0.5], [10.0, 0.0, 0.5], [30.0, 0.0, 0.5]])
    gt = torch.tensor([[0.0, 0.0, 0.0, 4.5, 1.9, 1.6, math.pi],
                       [10.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.2]])
    t = head.get_targets(centres, torch.zeros(3, dtype=torch.int64), [gt],
                         [torch.zeros(2, dtype=torch.int64)])
    losses = head.loss(out, t)
    # cross entropy (weight 0.2) of bins [1, 0] averaged over the 2 positives
    expect = 0.2 * torch.nn.functional.cross_entropy(out.dir_logits[:2, 0],
                                                     torch.tensor([1, 0]))
    torch.testing.assert_close(losses['loss_dir.task0'], expect)
    sum(losses.values()).backward()
    assert all(p.grad is not None for p in head.parameters())
    # decoding: the regression points the wrong way (yaw 0 for a GT of π), the bin wins
    codes = encode_cluster_boxes(gt[[0]].clone().index_fill_(1, torch.tensor([6]), 0.0),
                                 centres[[0]])[:, None]
    for logits, expect_yaw in (([0.0, 5.0], -math.pi), ([5.0, 0.0], 0.0)):
        o = ClusterHeadOutput(torch.tensor([[3.0]]), codes, torch.tensor([[logits]]))
        prop = head.get_proposals(o, centres[[0]], torch.zeros(1, dtype=torch.int64), 1)[0]
        assert abs(prop.boxes[0, 6].item() - expect_yaw) < 1e-5


def test_direction_classifier_for_some_tasks_only():
    from ctrl_plugin.models.heads import ClusterHeadOutput
    cfg = dict(type='SparseClusterHead', in_channels=16, shared_channels=(32,),
               head_channels=8, num_classes=3, use_direction_classifier=True)
    every = MODELS.build(cfg)
    cars = MODELS.build(dict(cfg, direction_tasks=[0]))
    assert every.direction_tasks == (0, 1, 2) and cars.direction_tasks == (0,)
    assert ['dir' in task for task in cars.tasks] == [True, False, False]
    # two fewer branches of 32 * 8 + 8 * 8 + 2 * (8 + 8) + 8 * 2 + 2 parameters
    n = lambda m: sum(p.numel() for p in m.parameters())  # noqa: E731
    assert n(every) - n(cars) == 2 * (32 * 8 + 8 * 8 + 2 * (8 + 8) + 8 * 2 + 2)
    out = cars(torch.randn(4, 16))
    assert out.dir_logits.shape == (4, 3, 2) and (out.dir_logits[:, 1:] == 0).all()
    centres = torch.tensor([[0.0, 0.0, 0.5], [10.0, 0.0, 0.5], [20.0, 0.0, 0.5],
                            [30.0, 0.0, 0.5]])
    gt = torch.tensor([[0.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.3],
                       [10.0, 0.0, 0.0, 0.8, 0.6, 1.7, 2.5],
                       [20.0, 0.0, 0.0, 1.8, 0.6, 1.7, -2.5]])
    t = cars.get_targets(centres, torch.zeros(4, dtype=torch.int64), [gt],
                         torch.tensor([[0, 1, 2]]))
    losses = cars.loss(out, t)
    assert 'loss_dir.task0' in losses
    assert 'loss_dir.task1' not in losses and 'loss_dir.task2' not in losses
    sum(losses.values()).backward()
    assert all(p.grad is not None for p in cars.parameters())
    # decoding: the bin turns the car; the pedestrian keeps its regressed yaw of 2.5 rad
    codes = torch.stack([encode_cluster_boxes(gt[[0]], centres[[0]])[0],
                         encode_cluster_boxes(gt[[1]], centres[[0]])[0],
                         encode_cluster_boxes(gt[[2]], centres[[0]])[0]])[None]
    logits = torch.tensor([[[0.0, 5.0], [5.0, 0.0], [5.0, 0.0]]])
    o = ClusterHeadOutput(torch.full((1, 3), 3.0), codes, logits)
    prop = cars.get_proposals(o, centres[[0]], torch.zeros(1, dtype=torch.int64), 1)[0]
    yaw = {int(lab): float(y) for lab, y in zip(prop.labels, prop.boxes[:, 6])}
    assert abs(yaw[0] - (0.3 - math.pi)) < 1e-5
    assert abs(yaw[1] - 2.5) < 1e-5 and abs(yaw[2] + 2.5) < 1e-5
    with pytest.raises(ValueError, match='direction_tasks'):
        MODELS.build(dict(cfg, direction_tasks=[3]))
