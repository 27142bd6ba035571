"""GroupCorrectionHead (FSD's second stage) through the registry: FSD's parameter count, the
RoI delta coder (round trip for several yaws, the π fold), forward on gathered points with an
empty RoI, the flip classifier's target, decoding and output."""
import math

import pytest
import torch
from mmdet3d.registry import MODELS

from ctrl_plugin.geometry import gather_roi_points
from ctrl_plugin.models.heads import decode_roi_deltas, encode_roi_deltas, roi_flip_target


def test_parameter_count_of_fsd():
    head = MODELS.build(dict(type='GroupCorrectionHead'))
    assert sum(p.numel() for p in head.parameters()) == 2462694  # the released FSD: 2,462,694


def test_delta_round_trip_and_heading_fold():
    rois = torch.tensor([[1.0, 2.0, -0.4, 4.0, 1.8, 1.5, y] for y in (0.0, 0.6, -2.8, 3.0)])
    gt = rois.clone()
    gt[:, :3] += torch.tensor([0.3, -0.2, 0.1])
    gt[:, 3:6] *= torch.tensor([1.1, 0.9, 1.05])
    gt[:, 6] += 0.2
    d = encode_roi_deltas(gt, rois)
    torch.testing.assert_close(decode_roi_deltas(d, rois), gt)
    # a GT heading opposite to the RoI's is folded: Δyaw small, the same box up to a π turn
    flipped = gt.clone()
    flipped[:, 6] += math.pi
    df = encode_roi_deltas(flipped, rois)
    assert (df[:, 6].abs() <= math.pi / 2 + 1e-6).all()
    torch.testing.assert_close(decode_roi_deltas(df, rois)[:, :6], gt[:, :6])


def test_forward_on_gathered_points_masks_empty_rois():
    torch.manual_seed(0)
    head = MODELS.build(dict(type='GroupCorrectionHead')).eval()
    pts = torch.cat([torch.randn(200, 3) * torch.tensor([1.5, 0.7, 0.5]) + torch.tensor(
        [0, 0, 0.8]), torch.rand(200, 2)], 1)
    rois = torch.tensor([[0.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.2], [40.0, 0, 0, 4.5, 1.9, 1.6, 0]])
    pairs = gather_roi_points(pts[:, :3], torch.zeros(200, dtype=torch.int64), rois,
                              torch.zeros(2, dtype=torch.int64))
    out = head(pts, torch.randn(200, 195), rois, pairs)
    assert out.non_empty.tolist() == [True, False]
    assert out.cls.shape == (2,) and out.reg.shape == (2, 7)
    assert out.cls[1] == 0 and (out.reg[1] == 0).all()


def test_corner_loss():
    from ctrl_plugin.geometry import box_corners_3d
    from ctrl_plugin.models.heads import corner_loss
    gt = torch.tensor([[1.0, 2.0, -0.5, 4.0, 2.0, 1.5, 0.4]] * 4)
    pred = gt.clone()
    pred[1, 6] += math.pi          # the flipped box: no loss
    pred[2, 0] += 0.5              # every corner 0.5 m off: Huber 0.5 * 0.25
    pred[3, :2] += 3.0 * torch.tensor([-math.sin(0.4), math.cos(0.4)])  # 3 m sideways: 3 - 0.5
    loss = corner_loss(pred, gt)
    torch.testing.assert_close(loss, torch.tensor([0.0, 0.0, 0.125, 2.5]), atol=1e-5,
                               rtol=0)
    c = box_corners_3d(gt[:1])
    assert c.shape == (1, 8, 3)
    torch.testing.assert_close(c[0, 4:, 2] - c[0, :4, 2], torch.full((4,), 1.5))


def test_flip_target_and_decoding_turn_the_folded_box_back():
    rois = torch.tensor([[1.0, 2.0, -0.4, 4.0, 1.8, 1.5, y] for y in (0.0, 0.6, -2.8, 3.0)])
    gt = rois.clone()
    gt[:, 6] += torch.tensor([0.2, math.pi - 0.3, -math.pi + 0.1, math.pi / 2 + 0.05])
    # |Δyaw| beyond π/2 (wrapped) is a flip, at most π/2 is not
    assert roi_flip_target(gt, rois).tolist() == [False, True, True, True]
    assert roi_flip_target(rois, rois).tolist() == [False] * 4
    d = encode_roi_deltas(gt, rois)
    out = decode_roi_deltas(d, rois, roi_flip_target(gt, rois))
    torch.testing.assert_close(out[:, :6], gt[:, :6])
    wrapped = torch.remainder(gt[:, 6] + math.pi, 2 * math.pi) - math.pi
    torch.testing.assert_close(torch.cos(out[:, 6] - wrapped), torch.ones(4))
    assert ((out[:, 6] > -math.pi) & (out[:, 6] <= math.pi)).all()
    # no flips: the same heading as without the argument (up to the wrap)
    a = decode_roi_deltas(d, rois, torch.zeros(4, dtype=torch.bool))[:, 6]
    torch.testing.assert_close(torch.cos(a - decode_roi_deltas(d, rois)[:, 6]), torch.ones(4))

def test_flip_classifier_gives_a_logit_per_roi_and_zero_for_empty_ones():
    torch.manual_seed(0)
    plain = MODELS.build(dict(type='GroupCorrectionHead'))
    head = MODELS.build(dict(type='GroupCorrectionHead', flip_classifier=True)).eval()
    extra = sum(p.numel() for p in head.parameters()) - sum(p.numel() for p in plain.parameters())
    # a third MLP of the cls widths: 1536·512 + 2·512 + 512·512 + 2·512 + 512 + 1
    assert extra == 1536 * 512 + 512 * 512 + 4 * 512 + 513
    pts = torch.cat([torch.randn(200, 3) + torch.tensor([0, 0, 0.8]), torch.rand(200, 2)], 1)
    rois = torch.tensor([[0.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.2], [40.0, 0, 0, 4.5, 1.9, 1.6, 0]])
    pairs = gather_roi_points(pts[:, :3], torch.zeros(200, dtype=torch.int64), rois,
                              torch.zeros(2, dtype=torch.int64))
    out = head(pts, torch.randn(200, 195), rois, pairs)
    assert out.flip.shape == (2,) and out.flip[1] == 0 and out.flip[0] != 0
    assert plain.eval()(pts, torch.randn(200, 195), rois, pairs).flip is None


def test_detached_flip_loss_trains_the_flip_mlp_only():
    pts = torch.cat([torch.randn(200, 3) + torch.tensor([0, 0, 0.8]), torch.rand(200, 2)], 1)
    rois = torch.tensor([[0.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.2]])
    pairs = gather_roi_points(pts[:, :3], torch.zeros(200, dtype=torch.int64), rois,
                              torch.zeros(1, dtype=torch.int64))
    feats = torch.randn(200, 195)
    for detach in (False, True):
        torch.manual_seed(0)
        head = MODELS.build(dict(type='GroupCorrectionHead', flip_classifier=True,
                                 flip_detach=detach)).eval()
        head(pts, feats, rois, pairs).flip.sum().backward()
        block_grad = sum(p.grad.abs().sum() for p in head.blocks.parameters()
                         if p.grad is not None)
        assert all(p.grad is not None and p.grad.abs().sum() > 0
                   for p in head.flip.parameters() if p.dim() > 1)
        # the shared blocks get the flip's gradient only when it is not detached
        assert (block_grad == 0) == detach


def test_detached_flip_without_the_flip_classifier_is_an_error():
    with pytest.raises(ValueError, match='flip_detach=True needs flip_classifier=True'):
        MODELS.build(dict(type='GroupCorrectionHead', flip_detach=True))
