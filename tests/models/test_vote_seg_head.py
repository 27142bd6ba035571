"""VoteSegHead (FSD's segmentation + voting) through the registry: parameter count, targets
(first containing box, gravity centre, batch), the vote encoding, the focal and vote losses
against hand formulas."""
import torch
from mmdet3d.registry import MODELS

from ctrl_plugin.models.heads import decode_votes, encode_votes


def head():
    return MODELS.build(dict(type='VoteSegHead', in_channels=67, hidden_channels=(128, 128),
                             num_classes=3))


def test_parameter_count_of_fsd():
    assert sum(p.numel() for p in head().parameters()) == 27020  # the released FSD: 27,020


def test_targets_first_box_gravity_centre_and_batches():
    h = head()
    xyz = torch.tensor([[0.0, 0.0, 0.5], [0.3, 0.0, 0.5], [5.0, 5.0, 0.5], [0.0, 0.0, 0.5]])
    batch = torch.tensor([0, 0, 0, 1])
    boxes0 = torch.tensor([[0.0, 0.0, 0.0, 4.0, 2.0, 1.6, 0.0],     # car
                           [0.2, 0.0, 0.0, 0.8, 0.8, 1.8, 0.0]])    # pedestrian inside it
    t = h.get_targets(xyz, batch, [boxes0, torch.zeros((0, 7))],
                      [torch.tensor([0, 1]), torch.zeros(0, dtype=torch.int64)])
    assert t.labels.tolist() == [0, 0, 3, 3]  # first box wins; outside / other sample: bg
    torch.testing.assert_close(decode_votes(t.votes[0]), torch.tensor([0.0, 0.0, 0.3]))
    torch.testing.assert_close(decode_votes(t.votes[1]), torch.tensor([-0.3, 0.0, 0.3]))
    assert (t.votes[2:] == 0).all()
    d = torch.tensor([-2.0, 0.25, 0.0, 9.0])
    torch.testing.assert_close(decode_votes(encode_votes(d)), d)


def test_losses_match_hand_formulas():
    torch.manual_seed(0)
    h = head()
    out = h(torch.randn(6, 67))
    labels = torch.tensor([0, 3, 2, 3, 1, 0])
    votes = torch.randn(6, 3) * (labels < 3)[:, None]
    from ctrl_plugin.models.heads import SegTargets
    loss = h.loss(out, SegTargets(labels, votes))
    onehot = torch.nn.functional.one_hot(labels, 4)[:, :3].float()
    p = out.logits.sigmoid()
    pt = (1 - p) * onehot + p * (1 - onehot)
    w = (0.8 * onehot + 0.2 * (1 - onehot)) * pt ** 3
    bce = torch.nn.functional.binary_cross_entropy_with_logits(out.logits, onehot,
                                                               reduction='none')
    torch.testing.assert_close(loss['loss_sem_seg'], (bce * w).mean())
    fg = labels < 3
    own = torch.stack([out.votes[i, 3 * c:3 * c + 3] for i, c in enumerate(labels) if c < 3])
    torch.testing.assert_close(loss['loss_vote'], (own - votes[fg]).abs().mean())
    empty = h.loss(out, SegTargets(torch.full((6,), 3), torch.zeros(6, 3)))
    assert empty['loss_vote'].item() == 0.0 and empty['loss_vote'].requires_grad
