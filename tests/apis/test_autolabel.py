"""Auto-labelling end to end on the tiny preset with the smoke refiner: labels, exports and the
report are written; a run killed mid-way and resumed redoes only unfinished work and equals an
uninterrupted run; a bad sequence is reported and skipped."""
import html.parser
import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ctrl_plugin.apis import AutoLabeler
from ctrl_plugin.sequences import read_sequence
from ctrl_plugin.structures import TrackSet

REPO = Path(__file__).resolve().parents[2]
SMOKE = str(REPO / 'configs' / 'smoke' / 'ctrl_refiner_smoke.py')


def config(ckpt, tta=False):
    return dict(custom_imports=dict(imports=['ctrl_plugin']),
                detector=dict(type='simulated', preset='waymo_offline_v2', seed=0),
                tracker=dict(type='BidirectionalImmortalTracker'),
                proposals=dict(rescorer=None, smoothing_window=5),
                track_data=dict(extra_width=2.0, max_points=64, seed=0),
                refiner=dict(config=SMOKE, checkpoint=ckpt, tta=tta),
                postprocess=[dict(type='EmptyBoxRemover', min_points=1),
                             dict(type='TrackCoherenceOptimizer', classes=['Car'])],
                report=dict(max_sequences=1, bev_frames=1, shapes=2))


class _Html(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def test_autolabel_writes_labels_exports_and_report(tiny_root, smoke_checkpoint, tmp_path):
    out = tmp_path / 'out'
    res = AutoLabeler(config(smoke_checkpoint)).run(str(tiny_root), str(out))
    names = sorted(os.listdir(tiny_root))
    assert res.sequences == names and not res.errors
    assert [s.run for s in res.stages.values()] == [2] * 7
    for name in names:
        seq = read_sequence(tiny_root / name)
        final = TrackSet.load(out / 'final' / f'{name}.npz')
        assert final.num_frames == len(seq) and len(final) > 0
        labels = read_sequence(out / 'labels' / name)  # trainable: our sequence format
        assert len(labels) == len(seq)
        assert sum(len(f.gt) for f in labels.frames) == sum(len(t) for t in final)
        labels.load_points(0)  # points referenced, not copied
        info = pickle.load(open(out / 'labels' / name / 'sequence.pkl', 'rb'))
        inst = [i for f in info['data_list'] for i in f['instances']]
        assert {'bbox_3d', 'bbox_label_3d', 'track_id', 'score', 'proposal_score', 'source',
                'num_lidar_pts'} <= set(inst[0])
        # the refiner's input score of the same track and frame, beside the refined one
        props = {(t.track_id, int(f)): s for t in TrackSet.load(out / 'proposals' /
                                                                f'{name}.npz')
                 for f, s in zip(t.frame_idx, t.scores)}
        frame_of = [k for k, f in enumerate(info['data_list']) for _ in f['instances']]
        assert all(abs(i['proposal_score'] - props[(i['track_id'], k)]) < 1e-9
                   for i, k in zip(inst, frame_of))
        assert any(abs(i['proposal_score'] - i['score']) > 1e-6 for i in inst)
        samples = pickle.load(open(out / 'det3d_samples' / f'{name}.pkl', 'rb'))
        assert len(samples) == len(seq)
        assert samples[0].pred_instances_3d.bboxes_3d.tensor.shape[1] == 7
        assert len(samples[0].pred_instances_3d.proposal_scores) == len(
            samples[0].pred_instances_3d.scores_3d)
    infos = pickle.load(open(out / 'infos.pkl', 'rb'))
    assert len(infos['data_list']) == 24
    npz = np.load(out / 'waymo_pred.npz')
    assert len(npz['box']) == sum(len(t) for n in names
                                  for t in TrackSet.load(out / 'final' / f'{n}.npz'))
    assert npz['proposal_score'].shape == npz['score'].shape
    assert not np.allclose(npz['proposal_score'], npz['score'])
    report = (out / 'report.md').read_text()
    assert '## Stages' in report and 'Quality against the GT' in report
    # labels from the simulated detector say so, in the report's headline and the metainfo
    assert 'simulated from the GT' in report.split('## Stages')[0]
    assert read_sequence(out / 'labels' / names[0]).metainfo['provenance']['detector'][
        'simulated_from_gt'] is True
    parser = _Html()
    parser.feed((out / 'report.html').read_text())
    imgs = [a for t, a in parser.tags if t == 'img']
    assert imgs and all(a['src'].startswith('data:image/png;base64,') for a in imgs)
    assert any(t == 'table' for t, _ in parser.tags)
    # everything up to date: a resumed run redoes nothing and changes nothing
    again = AutoLabeler(config(smoke_checkpoint)).run(str(tiny_root), str(out), resume=True)
    assert [s.run for s in again.stages.values()] == [0] * 7
    # another tracker setting invalidates the tracks and everything after them, not the
    # detections
    cfg = config(smoke_checkpoint)
    cfg['tracker'] = dict(type='BidirectionalImmortalTracker', extend_frames=5)
    third = AutoLabeler(cfg).run(str(tiny_root), str(out), resume=True)
    assert third.stages['detect'].run == 0 and third.stages['track'].run == 2
    assert third.stages['export'].run == 2
    # the refiner for cars only: the refine stage is redone (nothing before it), the car
    # tracks are the refiner's as before, every other track is its proposal again
    every = {n: {t.track_id: t for t in TrackSet.load(out / 'refined' / f'{n}.npz')}
             for n in names}
    cfg['refiner'] = dict(config=SMOKE, checkpoint=smoke_checkpoint, classes=['Car'])
    fourth = AutoLabeler(cfg).run(str(tiny_root), str(out), resume=True)
    assert [fourth.stages[k].run for k in ('detect', 'track', 'proposals', 'trackdata',
                                          'refine')] == [0, 0, 0, 0, 2]
    kept = changed = 0
    for name in names:
        props = {t.track_id: t for t in TrackSet.load(out / 'proposals' / f'{name}.npz')}
        refined = TrackSet.load(out / 'refined' / f'{name}.npz')
        assert sorted(t.track_id for t in refined) == sorted(props)
        for t in refined:
            want = every[name][t.track_id] if t.label == 0 else props[t.track_id]
            np.testing.assert_array_equal(t.boxes_world, want.boxes_world)
            np.testing.assert_array_equal(t.scores, want.scores)
            kept += t.label != 0
            changed += t.label == 0 and not np.array_equal(t.boxes_world,
                                                           props[t.track_id].boxes_world)
    assert kept and changed
    # the report and the labels' provenance say which classes were refined
    report = (out / 'report.md').read_text()
    assert 'for Car (every other class: its proposals)' in report
    assert 'for Car only (every other class keeps its proposals)' in report
    assert read_sequence(out / 'labels' / names[0]).metainfo['provenance']['refiner'][
        'classes'] == ['Car']


def test_killed_run_resumes_to_the_same_result(tiny_root, smoke_checkpoint, tmp_path):
    cfg_path = tmp_path / 'autolabel_cfg.py'
    cfg_path.write_text(''.join(f'{k} = {v!r}\n' for k, v in config(smoke_checkpoint).items()))
    cmd = [sys.executable, str(REPO / 'tools' / 'autolabel.py'), str(cfg_path), '--seq-root',
           str(tiny_root), '--out']
    ref = tmp_path / 'uninterrupted'
    subprocess.run(cmd + [str(ref)], check=True, cwd=REPO, capture_output=True)
    out = tmp_path / 'killed'
    first = sorted(os.listdir(tiny_root))[0]
    proc = subprocess.Popen(cmd + [str(out)], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    marker = out / 'tracks' / f'{first}.npz.key.json'
    deadline = time.time() + 120
    while not marker.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert marker.exists() and not (out / 'report.md').exists()
    subprocess.run(cmd + [str(out), '--resume'], check=True, cwd=REPO, capture_output=True)
    stages = json.loads((out / 'manifest.json').read_text())['stages']
    assert stages['detect']['kept'] >= 1 and stages['track']['kept'] >= 1  # not redone
    for name in sorted(os.listdir(tiny_root)):
        a = TrackSet.load(ref / 'final' / f'{name}.npz')
        b = TrackSet.load(out / 'final' / f'{name}.npz')
        assert [t.track_id for t in a] == [t.track_id for t in b]
        for ta, tb in zip(a, b):
            assert np.array_equal(ta.frame_idx, tb.frame_idx)
            assert np.allclose(ta.boxes_world, tb.boxes_world, atol=1e-6)
            assert np.allclose(ta.scores, tb.scores, atol=1e-6)


def test_bad_sequence_is_reported_and_skipped(tiny_root, tmp_path):
    root = tmp_path / 'seqs'
    shutil.copytree(tiny_root, root)
    bad = sorted(os.listdir(root))[0]
    (root / bad / 'sequence.pkl').write_bytes(b'\x80\x04 not a pickle')
    cfg = config(None)
    cfg['refiner'] = dict(config=None)
    res = AutoLabeler(cfg).run(str(root), str(tmp_path / 'out'))
    assert list(res.errors) == [bad] and 'sequence.pkl' in res.errors[bad]
    assert res.sequences == sorted(os.listdir(root))[1:]
    assert bad in (tmp_path / 'out' / 'report.md').read_text()
    assert json.loads((tmp_path / 'out' / 'errors.json').read_text()) == res.errors
    with pytest.raises(ValueError, match='sequence.pkl'):
        AutoLabeler(cfg).run(str(root), str(tmp_path / 'strict'), strict=True)


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match='detector.type'):
        AutoLabeler(dict(detector=dict(type='fsd')))
    for bad in (['Truck'], [], 'Car'):
        with pytest.raises(ValueError, match='refiner.classes'):
            AutoLabeler(dict(detector=dict(type='simulated'),
                             refiner=dict(config=SMOKE, checkpoint='x.pth', classes=bad)))
    with pytest.raises(ValueError, match='refiner.checkpoint'):
        AutoLabeler(dict(detector=dict(type='simulated'),
                         refiner=dict(config=SMOKE, checkpoint='/no/such.pth')))


def _register_centroid_detector():
    """A stand-in mmdet3d detector (registered once): one car box per frame at the mean of
    the points within 20 m, through the real Runner, dataset and DumpResults path."""
    import torch
    from mmdet3d.models.detectors import Base3DDetector
    from mmdet3d.registry import MODELS
    from mmdet3d.structures import LiDARInstance3DBoxes
    from mmengine.structures import InstanceData

    if 'CentroidTestDetector' in MODELS.module_dict:
        return

    @MODELS.register_module()
    class CentroidTestDetector(Base3DDetector):
        def __init__(self, data_preprocessor=None, init_cfg=None):
            super().__init__(data_preprocessor=data_preprocessor, init_cfg=init_cfg)
            self.offset = torch.nn.Parameter(torch.zeros(2))

        def extract_feat(self, batch_inputs_dict):
            return batch_inputs_dict['points']

        def loss(self, batch_inputs_dict, batch_data_samples):
            return dict(loss=self.offset.sum() * 0)

        def _forward(self, batch_inputs_dict, batch_data_samples=None):
            return self.extract_feat(batch_inputs_dict)

        def predict(self, batch_inputs_dict, batch_data_samples):
            for pts, sample in zip(batch_inputs_dict['points'], batch_data_samples):
                near = pts[pts[:, :2].norm(dim=1) < 20]
                xy = near[:, :2].mean(0) + self.offset
                inst = InstanceData()
                inst.bboxes_3d = LiDARInstance3DBoxes(torch.tensor(
                    [[float(xy[0]), float(xy[1]), -1.0, 4.5, 1.9, 1.6, 0.0]]))
                inst.scores_3d = torch.tensor([0.9])
                inst.labels_3d = torch.tensor([0])
                sample.pred_instances_3d = inst
            return batch_data_samples


def centroid_detector(tmp_path) -> dict:
    """``detector=dict(type='mmdet3d', …)`` of the stand-in detector: its config (the
    sequence-frame dataset base) and a checkpoint, written under ``tmp_path``."""
    import torch
    _register_centroid_detector()
    base = REPO / 'configs' / '_base_' / 'datasets' / 'sequence_frames_3class.py'
    det_cfg = tmp_path / 'centroid.py'
    det_cfg.write_text(
        f"_base_ = [{str(base)!r}]\n"
        "model = dict(type='CentroidTestDetector', data_preprocessor=dict("
        "type='Det3DDataPreprocessor'))\n"
        "test_dataloader = dict(num_workers=0, persistent_workers=False)\n"
        "test_cfg = dict(type='TestLoop')\n"
        "env_cfg = dict(dist_cfg=dict(backend='gloo'))\n")
    ckpt = tmp_path / 'centroid.pth'
    torch.save(dict(state_dict=dict(offset=torch.zeros(2)), meta={}), ckpt)
    return dict(type='mmdet3d', config=str(det_cfg), checkpoint=str(ckpt))


def test_any_mmdet3d_detector_through_the_test_loop(tiny_root, tmp_path):
    cfg = config(None)
    cfg['detector'] = centroid_detector(tmp_path)
    cfg['refiner'] = dict(config=None)
    cfg['postprocess'] = []
    out = tmp_path / 'out'
    res = AutoLabeler(cfg).run(str(tiny_root), str(out))
    assert not res.errors and res.stages['detector'].run == 2
    for name in sorted(os.listdir(tiny_root)):
        from ctrl_plugin.structures import SequenceDetections
        dets = SequenceDetections.load(out / 'detections' / f'{name}.npz')
        assert len(dets) == 12 and all(len(f) == 1 for f in dets.frames)
        assert np.allclose(dets.frames[0].bboxes_3d[0, 3:6], [4.5, 1.9, 1.6])
        assert len(TrackSet.load(out / 'final' / f'{name}.npz')) >= 1
    again = AutoLabeler(cfg).run(str(tiny_root), str(out), resume=True)
    assert again.stages['detector'].run == 0 and again.stages['detector'].kept == 2


def test_keep_proposals_outside_needs_the_same_tracks():
    from ctrl_plugin.apis.autolabel.refine import keep_proposals_outside
    from ctrl_plugin.structures import Track

    def track(tid, label, x):
        return Track(tid, label, np.array([0, 1]), np.array([[x, 0, 0, 4, 2, 1.5, 0]] * 2),
                     np.array([0.9, 0.8]))
    refined = TrackSet('s', [track('a', 0, 1.0), track('b', 1, 2.0)], 3)
    props = TrackSet('s', [track('b', 1, 5.0), track('a', 0, 6.0)], 3)
    out = keep_proposals_outside(refined, props, {0}, where='x.npz')
    assert [(t.track_id, t.boxes_world[0, 0]) for t in out] == [('a', 1.0), ('b', 5.0)]
    assert keep_proposals_outside(refined, props, {0, 1, 2}).tracks == refined.tracks
    with pytest.raises(ValueError, match='x.npz: the refined tracks'):
        keep_proposals_outside(refined, TrackSet('s', [track('a', 0, 1.0)], 3), {0},
                               where='x.npz')
    with pytest.raises(ValueError, match="x.npz: track 'b' has label 1"):
        keep_proposals_outside(refined, TrackSet('s', [track('a', 0, 1.0),
                                                       track('b', 2, 1.0)], 3), {0},
                               where='x.npz')
