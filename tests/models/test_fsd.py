"""FSD as a registered mmdet3d detector: the released structure (parameter count), the shared
Sparse UNet, instance grouping against a brute-force reference, losses and predictions of the
whole detector (batch-correct, clear errors), built from configs through the registry."""
from pathlib import Path

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes
from mmengine.config import Config
from mmengine.registry import init_default_scope
from mmengine.structures import InstanceData

from ctrl_plugin.models.task_modules import group_instances

REPO = Path(__file__).resolve().parents[2]
CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason='needs a CUDA device')


def _model(config: str, **changes):
    init_default_scope('mmdet3d')
    cfg = Config.fromfile(str(REPO / config))
    cfg.model.update(changes)
    return MODELS.build(cfg.model)


def test_released_waymo_config_has_the_released_parameter_count():
    model = _model('configs/fsd/fsd_waymo_1f.py')
    count = {n: sum(p.numel() for p in m.parameters()) for n, m in model.named_children()}
    # the released FSD: VFE 9,152 + UNet 18,034,048 (together our voxel backbone), seg head
    # 27,020, SIR 158,508, cluster head 3,618,203, RoI head 2,462,694; total 24,309,625
    assert count['backbone'] == 9152 + 18034048
    assert sum(p.numel() for p in model.backbone.unet.parameters()) == 18034048
    assert (count['seg_head'], count['sir'], count['cluster_head'], count['roi_head']) == (
        27020, 158508, 3618203, 2462694)
    assert sum(p.numel() for p in model.parameters()) == 24309625


def test_offline_waymo_config_adds_the_time_channel():
    model = _model('configs/fsd/fsd_waymo_9f.py')
    assert model.backbone.voxel_encoder.layers[0][0].in_features == 6 + 6  # + offsets
    assert model.sir.blocks[0].first[0].in_features == 85
    assert model.downsample == pytest.approx(0.05)


def test_simple_sparse_unet_keeps_the_input_voxels_in_order():
    init_default_scope('mmdet3d')
    unet = MODELS.build(dict(type='SimpleSparseUNet', in_channels=4, voxel_size=[1, 1, 1],
                             point_cloud_range=[0, 0, 0, 16, 16, 8], base_channels=4,
                             encoder_channels=[[4], [8, 8]], encoder_paddings=[[1], [1, 1]],
                             decoder_channels=[[8, 8, 4], [4, 4, 4]],
                             decoder_paddings=[[1, 1], [1, 1]])).eval()
    g = torch.Generator().manual_seed(0)
    cells = torch.randperm(16 * 16 * 8, generator=g)[:60]
    coords = torch.stack([torch.zeros_like(cells), cells // 256, (cells // 16) % 16, cells % 16],
                         1).int()
    feats = torch.randn(60, 4, generator=g)
    out = unet(feats, coords, 1)
    assert out.shape == (60, 4)
    perm = torch.randperm(60, generator=g)
    assert torch.allclose(unet(feats[perm], coords[perm], 1), out[perm], atol=1e-5)


def test_rotated_nms_keeps_what_mmcv_keeps():
    from mmcv.ops import nms_rotated

    from ctrl_plugin.models.task_modules.box_nms import rotated_nms
    g = torch.Generator().manual_seed(1)
    for trial in range(20):
        n = 60
        boxes = torch.cat([torch.rand(n, 2, generator=g) * 12, torch.zeros(n, 1),
                           0.5 + torch.rand(n, 2, generator=g) * 4, torch.ones(n, 1),
                           (torch.rand(n, 1, generator=g) - 0.5) * 6.3], 1)
        scores = torch.rand(n, generator=g)
        labels = torch.randint(0, 3, (n,), generator=g)
        _, ref = nms_rotated(boxes[:, [0, 1, 3, 4, 6]].contiguous(), scores, 0.25)
        assert rotated_nms(boxes, scores, 0.25).tolist() == ref.tolist(), trial
        # class-wise: mmcv per class (its CPU kernel is not class-aware with labels=)
        keep = []
        for c in range(3):
            idx = torch.nonzero(labels == c).flatten()
            _, k = nms_rotated(boxes[idx][:, [0, 1, 3, 4, 6]].contiguous(), scores[idx], 0.25)
            keep += idx[k].tolist()
        keep.sort(key=lambda i: -float(scores[i]))
        assert rotated_nms(boxes, scores, 0.25, labels).tolist() == keep, trial
    assert rotated_nms(boxes[:0], scores[:0], 0.25).numel() == 0


def _brute_force_groups(voted, batch, labels, sizes, dists, pcr, min_points):
    """Dense reference: voxel means per (class, sample, voxel), N x N BEV distances, scipy."""
    from scipy.sparse.csgraph import connected_components
    result = {}
    for c, (size, dist) in enumerate(zip(sizes, dists)):
        idx = np.nonzero(labels == c)[0]
        if not len(idx):
            continue
        cell = np.floor((voted[idx] - pcr[:3]) / size).astype(int)
        keys = [tuple([batch[i]] + list(k)) for i, k in zip(idx, cell)]
        uniq = sorted(set(keys))
        count = {k: keys.count(k) for k in uniq}
        keep = [k for k in uniq if count[k] >= min_points] or uniq
        nodes = np.array([voted[[i for i, kk in zip(idx, keys) if kk == k]].mean(0)
                          for k in keep])
        nb = np.array([k[0] for k in keep])
        d = np.linalg.norm(nodes[:, None, :2] - nodes[None, :, :2], axis=2)
        adj = (d < dist) & (nb[:, None] == nb[None, :])
        _, comp = connected_components(adj, directed=False)
        for i, k in zip(idx, keys):
            if k in keep:
                result[(c, int(i))] = (c, int(comp[keep.index(k)]))
    return result


def test_instance_grouping_matches_a_dense_reference_with_batches():
    rng = np.random.default_rng(3)
    voted = np.concatenate([rng.normal(m, 0.3, (25, 3)) for m in
                            ([0, 0, 0], [3, 0, 0], [0.5, 0.4, 0], [10, 10, 1])]).astype(np.float32)
    batch = rng.integers(0, 2, len(voted))
    labels = rng.integers(0, 2, len(voted))
    sizes, dists = [[0.3, 0.3, 6.0], [0.2, 0.2, 6.0]], [0.6, 0.4]
    pcr = np.array([-20, -20, -2, 20, 20, 4], np.float32)
    got = group_instances(torch.from_numpy(voted), torch.from_numpy(batch),
                          torch.from_numpy(labels), sizes, dists, pcr.tolist(), 2)
    ref = _brute_force_groups(voted, batch, labels, sizes, dists, pcr, 2)
    assert sorted(got.entry.tolist()) == sorted(i for _, i in ref)
    # same partition: two entries share a cluster here iff they do in the reference
    ours = {int(e): int(k) for e, k in zip(got.entry, got.cluster)}
    entries = sorted(ours)
    for a in entries[::3]:
        for b in entries[1::4]:
            ra, rb = ref[(int(labels[a]), a)], ref[(int(labels[b]), b)]
            assert (ours[a] == ours[b]) == (ra == rb)
    # each cluster lies in one sample and one class; centres are the mean voted centres
    for k in range(got.num):
        members = got.entry[got.cluster == k]
        assert set(batch[members.numpy()].tolist()) == {int(got.batch[k])}
        assert set(labels[members.numpy()].tolist()) == {int(got.labels[k])}
        assert torch.allclose(got.centres[k], torch.from_numpy(voted[members.numpy()]).mean(0),
                              atol=1e-5)


def _scene(seed: int, with_gt: bool = True):
    """One frame: ground, a car (class 0) and a pedestrian (class 1), 5 point columns (x, y, z,
    intensity, time); boxes LiDAR bottom-centre."""
    rng = np.random.default_rng(seed)
    boxes = np.array([[8.0 + seed, 2.0, -1.0, 4.5, 1.9, 1.6, 0.3],
                      [-6.0, -4.0 - seed, -1.0, 0.8, 0.8, 1.8, 0.0]], np.float32)
    pts = [np.c_[rng.uniform(-30, 30, (800, 2)), np.full(800, -1.0)]]
    for b in boxes:
        local = rng.uniform(-0.5, 0.5, (150, 3)) * b[3:6]
        c, s = np.cos(b[6]), np.sin(b[6])
        pts.append(np.c_[b[0] + local[:, 0] * c - local[:, 1] * s,
                         b[1] + local[:, 0] * s + local[:, 1] * c, b[2] + b[5] / 2 + local[:, 2]])
    xyz = np.concatenate(pts)
    points = np.c_[xyz, rng.uniform(0, 1, len(xyz)), rng.choice([-0.1, 0.0, 0.1], len(xyz))]
    ds = Det3DDataSample(metainfo=dict(box_type_3d=LiDARInstance3DBoxes))
    gt = InstanceData()
    keep = slice(None) if with_gt else slice(0, 0)
    gt.bboxes_3d = LiDARInstance3DBoxes(torch.from_numpy(boxes[keep]))
    gt.labels_3d = torch.tensor([0, 1])[keep]
    ds.gt_instances_3d = gt
    return torch.from_numpy(points.astype(np.float32)), ds


def _smoke(**changes):
    torch.manual_seed(0)
    return _model('configs/smoke/fsd_smoke.py', **changes)


def test_loss_has_every_stage_and_is_finite_with_gradients():
    model = _smoke().train()
    model.fsd_iteration = 0  # top-k warm-up
    (p0, d0), (p1, d1) = _scene(0), _scene(1)
    losses = model.loss(dict(points=[p0, p1]), [d0, d1])
    for key in ('loss_sem_seg', 'loss_vote', 'loss_cls.task0', 'loss_center.task1',
                'loss_rcnn_cls', 'loss_rcnn_bbox', 'loss_rcnn_corner'):
        assert key in losses and torch.isfinite(losses[key]), key
    sum(losses.values()).backward()
    assert model.backbone.unet.conv_input[0].weight.grad.abs().sum() > 0
    assert model.roi_head.cls[-1].weight.grad.abs().sum() > 0
    model.fsd_iteration = 10**6  # plain thresholds after the warm-up
    losses = model.loss(dict(points=[p0, p1]), [d0, d1])
    assert all(torch.isfinite(v) for v in losses.values())


def test_flip_classifier_is_trained_and_turns_predicted_boxes():
    roi_head = Config.fromfile(str(REPO / 'configs/smoke/fsd_smoke.py')).model.roi_head
    model = _smoke(roi_head=dict(roi_head, flip_classifier=True)).train()
    model.fsd_iteration = 0
    (p0, d0), (p1, d1) = _scene(0), _scene(1)
    losses = model.loss(dict(points=[p0, p1]), [d0, d1])
    assert torch.isfinite(losses['loss_rcnn_flip'])
    sum(losses.values()).backward()
    assert model.roi_head.flip[-1].weight.grad.abs().sum() > 0
    model.eval()
    model.test_cfg.update(score_thr=0.0, max_num=50)
    keep = model.predict(dict(points=[p0]), [d0.clone()])[0].pred_instances_3d
    with torch.no_grad():  # every logit "flipped": the same boxes turned by π
        model.roi_head.flip[-1].weight.zero_()
        model.roi_head.flip[-1].bias.fill_(5.0)
    turned = model.predict(dict(points=[p0]), [d0.clone()])[0].pred_instances_3d
    with torch.no_grad():
        model.roi_head.flip[-1].bias.fill_(-5.0)
    plain = model.predict(dict(points=[p0]), [d0.clone()])[0].pred_instances_3d
    a, b = plain.bboxes_3d.tensor, turned.bboxes_3d.tensor
    assert len(a) == len(b) > 0 and len(keep) > 0
    torch.testing.assert_close(b[:, :6], a[:, :6], atol=1e-2, rtol=0)
    torch.testing.assert_close(torch.cos(b[:, 6] - a[:, 6]), -torch.ones(len(a)), atol=1e-4,
                               rtol=0)


def test_loss_without_gt_is_finite():
    model = _smoke().train()
    model.fsd_iteration = 0
    p, d = _scene(0, with_gt=False)
    losses = model.loss(dict(points=[p]), [d])
    assert all(torch.isfinite(v) for v in losses.values())
    sum(losses.values()).backward()


def test_predict_returns_lidar_boxes_and_is_batch_correct(one_thread):
    model = _smoke(test_cfg=dict(score_thr=0.0, max_num=50)).eval()
    (p0, d0), (p1, d1) = _scene(0), _scene(1)
    both = model.predict(dict(points=[p0, p1]), [d0.clone(), d1.clone()])
    alone = model.predict(dict(points=[p1]), [d1.clone()])
    pred = both[1].pred_instances_3d
    assert isinstance(pred.bboxes_3d, LiDARInstance3DBoxes)
    assert len(pred.scores_3d) == len(pred.labels_3d) == len(pred.bboxes_3d) > 0
    assert ((pred.scores_3d >= 0) & (pred.scores_3d <= 1)).all()
    ref = alone[0].pred_instances_3d
    # one thread (fixture): with two, spconv's CPU kernels sum in a run-dependent order, and
    # this untrained model's near-tied boxes then move by centimetres or swap places. Mixing
    # samples would change the boxes by metres or their number.
    assert pred.bboxes_3d.tensor.shape == ref.bboxes_3d.tensor.shape
    assert torch.allclose(pred.bboxes_3d.tensor, ref.bboxes_3d.tensor, atol=1e-4)
    assert torch.allclose(pred.scores_3d, ref.scores_3d, atol=1e-5)


def test_predict_without_roi_head_gives_the_proposals():
    model = _smoke(roi_head=None, test_cfg=dict(score_thr=0.0, max_num=50)).eval()
    p, d = _scene(0)
    pred = model.predict(dict(points=[p]), [d])[0].pred_instances_3d
    assert pred.bboxes_3d.tensor.shape[1] == 7 and len(pred.scores_3d) > 0


def test_bad_input_gives_clear_errors():
    p, d = _scene(0)
    p[3, 1] = float('nan')
    with pytest.raises(ValueError, match='sample 0 .*non-finite'):
        _smoke().eval().predict(dict(points=[p]), [d])
    with pytest.raises(ValueError, match='score_thresholds needs one value per class'):
        _smoke(score_thresholds=[0.3])
    with pytest.raises(ValueError, match='unknown train_cfg'):
        _smoke(train_cfg=dict(topK=5))


def test_shared_backbone_forward_matches_its_voxel_features():
    init_default_scope('mmdet3d')
    net = MODELS.build(dict(type='TrackSparseUNet', in_channels=5, voxel_size=[0.5, 0.5, 0.5],
                            point_cloud_range=[-16, -16, -2, 16, 16, 4], out_channels=6,
                            voxel_encoder=dict(type='DynamicScatterVFE', feat_channels=[8, 8]),
                            unet=dict(type='SimpleSparseUNet', base_channels=8,
                                      encoder_channels=[[8], [8, 8]],
                                      encoder_paddings=[[1], [1, 1]],
                                      decoder_channels=[[8, 8, 8], [8, 8, 8]],
                                      decoder_paddings=[[1, 1], [1, 1]]))).eval()
    p, _ = _scene(0)
    p = p[(p[:, :2].abs() < 20).all(1)]
    batch = torch.zeros(len(p), dtype=torch.int64)
    out = net(p[:, :3], p, batch, 1)
    vox = net.forward_voxels(p, batch, 1)
    inside = vox.point_voxel >= 0
    assert (~inside).any() and out.shape == (len(p), 6)
    # two passes through spconv (its CPU kernels sum in a thread-dependent order: up to
    # ~2e-3 apart here)
    assert torch.allclose(out[inside], net.out(vox.features)[vox.point_voxel[inside]], atol=1e-2)
    assert (out[~inside] == 0).all()
    with pytest.raises(ValueError, match='needs unet'):
        MODELS.build(dict(type='TrackSparseUNet', in_channels=5,
                          voxel_encoder=dict(type='DynamicScatterVFE')))


@CUDA
def test_cuda_predictions_match_cpu():
    model = _smoke(test_cfg=dict(score_thr=0.0)).eval()
    p, d = _scene(0)
    cpu = model.predict(dict(points=[p]), [d.clone()])[0].pred_instances_3d
    gpu = model.cuda().predict(dict(points=[p.cuda()]), [d.clone()])[0].pred_instances_3d
    assert torch.allclose(cpu.bboxes_3d.tensor, gpu.bboxes_3d.tensor, atol=1e-3)
