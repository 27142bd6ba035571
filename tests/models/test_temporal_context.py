import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS

from ctrl_plugin.models.task_modules import relative_boxes, temporal_neighbours
from tests.models.test_refiner import SMALL_BACKBONE, SMALL_HEAD, track_batch


def test_temporal_neighbours_golden():
    batch = torch.tensor([0, 0, 0, 1, 1])
    pairs = temporal_neighbours(batch, window=1)
    got = sorted(zip(pairs.centre.tolist(), pairs.neighbour.tolist(), pairs.step.tolist()))
    assert got == [(0, 0, 0), (0, 1, 1), (1, 0, -1), (1, 1, 0), (1, 2, 1), (2, 1, -1),
                   (2, 2, 0), (3, 3, 0), (3, 4, 1), (4, 3, -1), (4, 4, 0)]
    empty = temporal_neighbours(torch.zeros(0, dtype=torch.int64), window=3)
    assert empty.centre.numel() == 0


def test_relative_boxes_of_self_and_of_a_shifted_box():
    boxes = torch.tensor([[0.0, 0.0, 0.0, 4.0, 3.0, 1.5, 0.3],
                          [5.0, 0.0, 0.0, 4.0, 3.0, 1.5, 0.3 + np.pi / 2]])
    rel = relative_boxes(boxes, torch.tensor([0, 0]), torch.tensor([0, 1]))
    torch.testing.assert_close(rel[0], torch.tensor([0, 0, 0, 0, 0, 0, 0, 0, 1.0]))
    # 5 m along x over the 5 m BEV diagonal, a quarter turn
    torch.testing.assert_close(rel[1], torch.tensor([1.0, 0, 0, 0, 0, 0, np.pi / 2, 1, 0]),
                               atol=1e-6, rtol=0)


def context_inputs(n_tracks):
    b = track_batch(shift=0.3, n_tracks=n_tracks)
    return (torch.randn(b['proposals'].shape[0], 16, generator=torch.Generator().manual_seed(0)),
            b['proposals'], b['proposal_batch'], b['proposal_frame'], b['proposal_scores'],
            torch.ones_like(b['proposal_frame'], dtype=torch.bool))


def test_context_from_config_shapes_and_track_independence():
    torch.manual_seed(0)
    ctx = MODELS.build(dict(type='TrackTemporalContext', in_channels=16, channels=8, window=3))
    one = ctx(*context_inputs(1))
    two = ctx(*context_inputs(2))
    assert one.features.shape == (12, 24) and two.features.shape == (24, 24)
    assert one.box_mean.shape == (12, 18)
    # another track in the batch does not change the first track's context
    torch.testing.assert_close(two.features[:12], one.features)
    torch.testing.assert_close(two.box_mean[:12], one.box_mean)
    empty = ctx(torch.zeros(0, 16), torch.zeros(0, 7), torch.zeros(0, dtype=torch.int64),
                torch.zeros(0, dtype=torch.int64), torch.zeros(0), torch.zeros(0, dtype=torch.bool))
    assert empty.features.shape == (0, 24) and empty.box_mean.shape == (0, 18)


def test_box_mean_is_the_neighbours_average_offset():
    """Proposals of a static object at x = 0, 1, 0, 1, ... (BEV diagonal 5 m): the mean
    relative box of the others is the average x offset / 5, for all and observed ones."""
    ctx = MODELS.build(dict(type='TrackTemporalContext', in_channels=4, channels=4, window=1))
    boxes = torch.tensor([[float(i % 2), 0, 0, 4.0, 3.0, 1.5, 0.0] for i in range(4)])
    observed = torch.tensor([True, True, False, True])
    out = ctx(torch.zeros(4, 4), boxes, torch.zeros(4, dtype=torch.int64), torch.arange(4),
              torch.full((4,), 0.5), observed)
    # proposal 1 (x = 1): neighbours 0 and 2 at x = 0 -> mean dx = -1 / 5; observed: only 0
    torch.testing.assert_close(out.box_mean[1, 0], torch.tensor(-0.2))
    torch.testing.assert_close(out.box_mean[1, 9], torch.tensor(-0.2))
    # proposal 3: its only neighbour (2) is not observed -> observed mean 0
    torch.testing.assert_close(out.box_mean[3, [0, 9]], torch.tensor([-0.2, 0.0]))


def test_refiner_with_track_context_trains_every_parameter():
    torch.manual_seed(0)
    head = dict(SMALL_HEAD, track_context=dict(type='TrackTemporalContext', channels=8, window=2))
    model = MODELS.build(dict(type='TrackRefiner', backbone=SMALL_BACKBONE, head=head))
    batch = track_batch(shift=0.4)
    batch['proposal_source'] = torch.zeros_like(batch['proposal_frame'])
    data = model.data_preprocessor(batch, True)
    sum(model.loss(**data).values()).backward()
    missing = [n for n, p in model.named_parameters() if p.requires_grad and (
        p.grad is None or not p.grad.abs().sum() > 0)]
    assert not missing, missing
    model.eval()
    with torch.no_grad():
        res = model.predict(**model.data_preprocessor(track_batch(), False))
    boxes = res[0].pred_instances_3d.bboxes_3d.tensor.numpy()
    assert boxes.shape == (12, 7)
    # the regression starts near the proposal
    np.testing.assert_allclose(boxes, track_batch()['proposals'][:12].numpy(), atol=0.05)


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs a CUDA device')
def test_context_cuda_matches_cpu():
    torch.manual_seed(0)
    ctx = MODELS.build(dict(type='TrackTemporalContext', in_channels=16, channels=8, window=3))
    inputs = context_inputs(2)
    cpu = ctx(*inputs)
    gpu = ctx.cuda()(*[x.cuda() for x in inputs])
    torch.testing.assert_close(gpu.features.cpu(), cpu.features, atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(gpu.box_mean.cpu(), cpu.box_mean, atol=1e-5, rtol=1e-4)
