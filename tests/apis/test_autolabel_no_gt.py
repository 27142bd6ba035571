"""Labelling sequences without any annotation: with a detection directory, a DumpResults
pickle and an mmdet3d config + checkpoint, the labels equal those of the same run on the
same sequences with GT, box for box (GT only feeds the quality table), and the report says
that quality is not scored."""
import os
from pathlib import Path

import numpy as np
import pytest

from ctrl_plugin.apis import AutoLabeler
from ctrl_plugin.sequences import FrameData, read_sequence, write_sequence
from ctrl_plugin.structures import TrackSet
from tests.apis.test_autolabel import centroid_detector, config

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def no_gt_root(tiny_root, tmp_path_factory):
    """The tiny sequences with every annotation removed (points and poses kept)."""
    root = tmp_path_factory.mktemp('no_gt') / 'seqs'
    for name in sorted(os.listdir(tiny_root)):
        seq = read_sequence(tiny_root / name)
        frames = [FrameData(f.timestamp, f.ego2world, seq.load_points(i), None, f.sample_idx)
                  for i, f in enumerate(seq.frames)]
        write_sequence(root, name, frames, seq.metainfo)
    return root


def assert_same_labels(a_dir, b_dir, names):
    for name in names:
        a, b = TrackSet.load(a_dir / f'{name}.npz'), TrackSet.load(b_dir / f'{name}.npz')
        assert len(a) > 0 and [t.track_id for t in a] == [t.track_id for t in b]
        for ta, tb in zip(a, b):
            np.testing.assert_array_equal(ta.frame_idx, tb.frame_idx)
            np.testing.assert_array_equal(ta.source, tb.source)
            np.testing.assert_allclose(ta.boxes_world, tb.boxes_world, atol=1e-6)
            np.testing.assert_allclose(ta.scores, tb.scores, atol=1e-6)


def test_labels_without_gt_equal_labels_with_gt(tiny_root, no_gt_root, smoke_checkpoint,
                                                tmp_path):
    names = sorted(os.listdir(tiny_root))
    assert all(f.gt is None for n in names for f in read_sequence(no_gt_root / n).frames)
    base = config(smoke_checkpoint)
    base['postprocess'] = []  # the stand-in detector's boxes hold no points: keep them
    # the detector run on the labelled copy: its detections and its DumpResults pickle are
    # the inputs of the other two sources
    mm = dict(base, detector=centroid_detector(tmp_path))
    with_gt = AutoLabeler(mm).run(str(tiny_root), str(tmp_path / 'mm_gt'))
    assert not with_gt.errors and 'Car' in with_gt.quality
    sources = {
        'mmdet3d': mm['detector'],
        'results': dict(type='results',
                        path=str(tmp_path / 'mm_gt' / 'work_detector' / 'results.pkl')),
        'directory': dict(type='directory', path=str(tmp_path / 'mm_gt' / 'detections')),
    }
    for kind, det in sources.items():
        out = tmp_path / f'{kind}_no_gt'
        res = AutoLabeler(dict(base, detector=det)).run(str(no_gt_root), str(out))
        assert not res.errors and res.sequences == names, kind
        assert_same_labels(tmp_path / 'mm_gt' / 'final', out / 'final', names)
        assert 'no GT: quality not scored' in res.quality, kind
        assert 'no GT: quality not scored' in (out / 'quality.txt').read_text()
        assert 'no GT: quality not scored' in (out / 'report.md').read_text()
        labels = read_sequence(out / 'labels' / names[0])
        assert sum(len(f.gt) for f in labels.frames) == sum(
            len(t) for t in TrackSet.load(out / 'final' / f'{names[0]}.npz'))
        check_provenance(out, names[0], kind)


def check_provenance(out, name, kind):
    """Every export records what made it: detector (its type and the content key of its
    files), tracker, refiner (config / checkpoint keys), post-processing, version."""
    import json
    import pickle
    prov = read_sequence(out / 'labels' / name).metainfo['provenance']
    assert prov['detector']['type'] == kind and prov['detector']['simulated_from_gt'] is False
    if kind != 'directory':
        assert prov['detector']['content_key']
    assert prov['made_by']['package'] == 'ctrl_plugin' and prov['made_by']['version']
    assert prov['tracker']['type'] == 'BidirectionalImmortalTracker'
    assert prov['refiner']['checkpoint_key'] and prov['postprocess'] == []
    infos = pickle.loads((out / 'infos.pkl').read_bytes())
    assert infos['metainfo']['provenance'] == prov
    samples = pickle.loads((out / 'det3d_samples' / f'{name}.pkl').read_bytes())
    assert samples[0].metainfo['provenance'] == prov
    with np.load(out / 'waymo_pred.npz') as npz:
        assert json.loads(str(npz['meta']))['provenance'] == prov
    assert 'Made by ctrl_plugin' in (out / 'report.md').read_text()


def test_a_detector_trains_on_the_exported_labels(tiny_root, smoke_checkpoint, tmp_path):
    """The labels a user gets are training data: mmdet3d's ``Det3DDataset`` reads the
    exported ``infos.pkl`` (points by path, boxes and labels), and the smoke FSD trains on
    the exported label sequences with the mmdet3d CLI (one short epoch)."""
    import torch
    from mmdet3d.datasets import Det3DDataset
    from mmengine.registry import init_default_scope
    cfg = config(smoke_checkpoint)
    cfg['postprocess'] = [dict(type='EmptyBoxRemover', min_points=1)]
    out = tmp_path / 'out'
    res = AutoLabeler(cfg).run(str(tiny_root), str(out))
    assert not res.errors
    names = sorted(os.listdir(tiny_root))
    finals = {n: TrackSet.load(out / 'final' / f'{n}.npz') for n in names}

    class LabelInfos(Det3DDataset):
        METAINFO = dict(classes=('Car', 'Pedestrian', 'Cyclist'))

    init_default_scope('mmdet3d')
    ds = LabelInfos(data_root='', ann_file=str(out / 'infos.pkl'), data_prefix=dict(pts=''),
                    pipeline=[dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=5,
                                   use_dim=4),
                              dict(type='LoadAnnotations3D', with_bbox_3d=True,
                                   with_label_3d=True),
                              dict(type='Pack3DDetInputs',
                                   keys=['points', 'gt_bboxes_3d', 'gt_labels_3d'])],
                    filter_empty_gt=False, box_type_3d='LiDAR')
    assert len(ds) == 24
    sample = ds[0]
    first = finals[names[0]].by_frame().get(0)
    boxes = sample['data_samples'].gt_instances_3d.bboxes_3d  # the base class keeps arrays
    boxes = getattr(boxes, 'tensor', boxes)
    assert boxes.shape[0] == (0 if first is None else len(first.track_ids))
    assert sample['inputs']['points'].shape[1] == 4 and torch.isfinite(boxes).all()
    fsd = str(REPO / 'configs' / 'smoke' / 'fsd_smoke.py')
    opts = [f'{k}_dataloader.dataset.data_root={out / "labels"}' for k in ('train', 'val',
                                                                          'test')]
    work = tmp_path / 'fsd'
    from tests.conftest import load_tool
    assert load_tool('train').main([fsd, '--work-dir', str(work), '--cfg-options', *opts,
                                    'train_dataloader.dataset.frame_interval=4',
                                    'train_cfg.val_interval=5']) == 0
    assert (work / 'epoch_1.pth').is_file()
