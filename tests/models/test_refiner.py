import math

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS

from ctrl_plugin.datasets.transforms import collate_tracks
from ctrl_plugin.models.heads import group_points
from ctrl_plugin.models.task_modules import assign_track
from ctrl_plugin.models.task_modules.box_coder import decode, encode

SMALL_BACKBONE = dict(type='TrackSparseUNet', in_channels=6, voxel_size=(0.2, 0.2, 0.2),
                      point_cloud_range=(-64.0, -64.0, -4.0, 64.0, 64.0, 8.0),
                      base_channels=8, encoder_channels=((8,), (16, 16), (16, 16)),
                      decoder_channels=((16, 16, 16), (16, 16, 8), (8, 8, 8)), out_channels=16)
SMALL_HEAD = dict(type='TrackRefineHead', channels=16, num_blocks=3, mlp_channels=(32,),
                  dropout=0.0)


def test_box_coder_round_trip():
    g = torch.Generator().manual_seed(0)
    props = torch.cat([torch.randn(100, 3, generator=g) * 10, torch.rand(100, 3, generator=g) * 4
                       + 0.5, (torch.rand(100, 1, generator=g) - 0.5) * 6], 1).double()
    gt = props.clone()
    gt[:, :3] += torch.randn(100, 3, generator=g).double()
    gt[:, 3:6] *= 1 + 0.2 * torch.rand(100, 3, generator=g).double()
    gt[:, 6] += torch.randn(100, generator=g).double()
    back = decode(encode(gt, props), props)
    torch.testing.assert_close(back[:, :6], gt[:, :6])
    torch.testing.assert_close(torch.cos(back[:, 6] - gt[:, 6]), torch.ones(100).double())
    torch.testing.assert_close(encode(props, props), torch.zeros_like(props))


def track_batch(shift=0.0, seed=0, n_tracks=2):
    """Packed tracks: a car of 12 frames, its points sampled inside the GT box."""
    rng = np.random.default_rng(seed)
    samples = []
    for t in range(n_tracks):
        frames = np.arange(12)
        gt = np.array([[2.0 * f + 10 * t, 3.0, 0.0, 4.5, 1.9, 1.6, 0.1] for f in frames])
        pts = []
        for f, b in zip(frames, gt):
            local = rng.uniform(-0.48, 0.48, (60, 3)) * b[3:6]
            c, s = math.cos(b[6]), math.sin(b[6])
            pts.append(np.c_[b[0] + c * local[:, 0] - s * local[:, 1],
                             b[1] + s * local[:, 0] + c * local[:, 1], b[5] / 2 + local[:, 2],
                             rng.uniform(0, 1, (60, 2)), np.full(60, 0.01 * f)])
        props = gt.copy()
        props[:, 0] += shift
        res = assign_track(frames, props, frames, gt, np.zeros(12), threshold=0.1)
        inputs = dict(points=torch.tensor(np.concatenate(pts), dtype=torch.float32),
                      point_frame=torch.repeat_interleave(torch.arange(12), 60),
                      proposals=torch.tensor(props, dtype=torch.float32),
                      proposal_frame=torch.arange(12),
                      proposal_scores=torch.full((12,), 0.8),
                      cls_target=torch.tensor(res.cls_target, dtype=torch.float32),
                      reg_target=torch.tensor(res.reg_target, dtype=torch.float32),
                      assigned_gt=torch.tensor(res.gt_index))
        samples.append(dict(inputs=inputs, metas=dict(track_id=str(t), label=0,
                                                     sequence_name='s',
                                                     ref_pose=np.eye(4))))
    return collate_tracks(samples)


def build_refiner():
    torch.manual_seed(0)
    return MODELS.build(dict(type='TrackRefiner', backbone=SMALL_BACKBONE, head=SMALL_HEAD))


def test_grouping_keeps_tracks_apart():
    batch = track_batch()
    pairs = group_points(batch['points'][:, :3], batch['point_batch'], batch['proposals'],
                         batch['proposal_batch'], margin=0.5, max_points=1000)
    assert torch.equal(batch['point_batch'][pairs.point_idx],
                       batch['proposal_batch'][pairs.roi_idx])
    # every proposal sees the points of several frames of its own track
    assert torch.bincount(pairs.roi_idx).min() > 60


def test_refiner_loss_backward_and_predict():
    model = build_refiner()
    data = model.data_preprocessor(track_batch(shift=0.4), True)
    losses = model.loss(**data)
    assert set(losses) == {'loss_cls', 'loss_reg'}
    sum(losses.values()).backward()
    missing = [n for n, p in model.named_parameters() if p.requires_grad and (
        p.grad is None or not torch.isfinite(p.grad).all())]
    assert not missing, missing
    model.eval()
    with torch.no_grad():
        results = model.predict(**model.data_preprocessor(track_batch(), False))
    from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes
    assert len(results) == 2 and all(isinstance(r, Det3DDataSample) for r in results)
    inst = results[0].pred_instances_3d
    assert isinstance(inst.bboxes_3d, LiDARInstance3DBoxes) and inst.bboxes_3d.tensor.shape == (
        12, 7)
    assert results[1].pred_instances_3d.frame_idx.tolist() == list(range(12))
    assert inst.labels_3d.tolist() == [0] * 12 and results[0].track_id == '0'
    assert bool(((inst.scores_3d > 0) & (inst.scores_3d < 1)).all())
    np.testing.assert_allclose(inst.boxes_world, inst.bboxes_3d.tensor.numpy(), atol=1e-5)


def test_loss_needs_targets():
    model = build_refiner()
    batch = track_batch()
    del batch['cls_target']
    with pytest.raises(KeyError, match='AssignTrackTargets'):
        model.loss(**model.data_preprocessor(batch, True))


def test_overfitting_one_track_prefers_the_gt_proposal():
    model = build_refiner()
    good = model.data_preprocessor(track_batch(shift=0.0, n_tracks=1), True)
    shifted = model.data_preprocessor(track_batch(shift=1.2, n_tracks=1), True)
    model.eval()
    with torch.no_grad():
        before = sum(model.loss(**good).values()).item()
    model.train()
    optim = torch.optim.Adam(model.parameters(), lr=3e-3)
    for _ in range(15):
        optim.zero_grad()
        loss = sum(model.loss(**good).values())
        loss.backward()
        optim.step()
    model.eval()
    with torch.no_grad():
        l_good = sum(model.loss(**good).values()).item()
        l_shift = sum(model.loss(**shifted).values()).item()
    assert l_good < 0.5 * before  # the steps taught it something
    assert l_good < l_shift


def test_track_refined_alone_equals_track_inside_a_batch():
    """Grouping, voxels and context are per track: a track's boxes and scores do not depend
    on which other tracks share its batch (they overlap it in space here)."""
    model = build_refiner()
    model.eval()
    with torch.no_grad():
        alone = model.predict(**model.data_preprocessor(track_batch(shift=0.3, n_tracks=1),
                                                        False))
        batch = model.predict(**model.data_preprocessor(track_batch(shift=0.3, n_tracks=3),
                                                        False))
    assert len(batch) == 3
    a, b = alone[0].pred_instances_3d, batch[0].pred_instances_3d
    np.testing.assert_allclose(b.bboxes_3d.tensor.numpy(), a.bboxes_3d.tensor.numpy(),
                               atol=1e-5)
    np.testing.assert_allclose(b.scores_3d.numpy(), a.scores_3d.numpy(), atol=1e-5)


def test_grouping_caps_pairs_with_a_batch_independent_seed():
    one, three = track_batch(n_tracks=1), track_batch(n_tracks=3)
    a = group_points(one['points'][:, :3], one['point_batch'], one['proposals'],
                     one['proposal_batch'], margin=0.5, max_points=50, seed=0)
    b = group_points(three['points'][:, :3], three['point_batch'], three['proposals'],
                     three['proposal_batch'], margin=0.5, max_points=50, seed=0)
    assert torch.bincount(a.roi_idx).max() == 50
    first = b.roi_idx < 12  # the proposals of track 0
    assert torch.equal(b.point_idx[first], a.point_idx) and torch.equal(b.roi_idx[first],
                                                                        a.roi_idx)


def test_inference_needs_no_gt(tmp_path):
    """The whole inference path (database without GT → TrackDataset → predict) runs with no
    GT anywhere (DESIGN: nothing at inference may read GT)."""
    import json

    from mmdet3d.registry import DATASETS

    from ctrl_plugin.sequences import write_sequence
    from ctrl_plugin.structures import FrameDetections, SequenceDetections
    from ctrl_plugin.track_database import build_sequence_track_data, write_database
    from ctrl_plugin.tracking import track_sequence
    from tests.conftest import make_frames
    frames = make_frames(6)
    dets = SequenceDetections('nogt', [FrameDetections(f.gt.bboxes_3d, [0.9], [0])
                                       for f in frames])
    seq = write_sequence(tmp_path / 's', 'nogt', [f._replace(gt=None) for f in frames], {})
    ts = track_sequence(dets, seq.timestamps, seq.poses)
    recs, gt, meta, stats = build_sequence_track_data(seq, ts, with_gt=False)
    assert gt is None
    write_database(str(tmp_path / 'nogt.npz'), 'nogt', recs, None, meta)
    (tmp_path / 'm.json').write_text(json.dumps(dict(split='test', sequences=[dict(
        name='nogt', file='nogt.npz', tracks=stats.tracks)])))
    ds = DATASETS.build(dict(type='TrackDataset', ann_file=str(tmp_path / 'm.json'),
                             test_mode=True, pipeline=[dict(type='PackTrackInputs')]))
    model = build_refiner().eval()
    batch = model.data_preprocessor(collate_tracks([ds[i] for i in range(len(ds))]), False)
    with torch.no_grad():
        (res,) = model.predict(**batch)
    assert res.pred_instances_3d.boxes_world.shape == (6, 7) and res.sequence_name == 'nogt'


def test_predictions_go_through_mmengine_evaluator_and_dump_results(tmp_path):
    """The per-track Det3DDataSamples pass mmengine's Evaluator (which calls to_dict()) into
    TrackRefineMetric-compatible dicts and into DumpResults' pickle."""
    import pickle

    from mmengine.evaluator import DumpResults, Evaluator
    model = build_refiner().eval()
    with torch.no_grad():
        samples = model.predict(**model.data_preprocessor(track_batch(), False))
    out = tmp_path / 'refined.pkl'
    evaluator = Evaluator([DumpResults(out_file_path=str(out))])
    evaluator.process(samples, data_batch=None)
    evaluator.evaluate(len(samples))
    dumped = pickle.loads(out.read_bytes())
    assert len(dumped) == 2 and dumped[1]['track_id'] == '1'
    inst = dumped[0]['pred_instances_3d']
    assert inst['bboxes_3d'].tensor.shape == (12, 7) and inst['frame_idx'].tolist() == list(
        range(12))
    assert inst['boxes_world'].shape == (12, 7)


def test_score_fusion_blends_refined_and_proposal_scores():
    torch.manual_seed(0)
    plain = MODELS.build(dict(type='TrackRefiner', backbone=SMALL_BACKBONE, head=SMALL_HEAD))
    torch.manual_seed(0)
    fused = MODELS.build(dict(type='TrackRefiner', backbone=SMALL_BACKBONE, head=SMALL_HEAD,
                              score_fusion=0.5))
    batch = track_batch()
    with torch.no_grad():
        a = plain.eval().predict(**plain.data_preprocessor(batch, False))
        b = fused.eval().predict(**fused.data_preprocessor(batch, False))
    sa, sb = a[0].pred_instances_3d.scores_3d, b[0].pred_instances_3d.scores_3d
    torch.testing.assert_close(sb, (sa * 0.8) ** 0.5)  # proposals score 0.8
    with pytest.raises(ValueError, match='score_fusion'):
        MODELS.build(dict(type='TrackRefiner', backbone=SMALL_BACKBONE, head=SMALL_HEAD,
                          score_fusion=1.5))
