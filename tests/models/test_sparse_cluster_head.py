"""SparseClusterHead (FSD's first stage) through the registry: FSD's parameter count, the box
code round trip, assignment by cluster centre in GT boxes per task, losses."""
import math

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
