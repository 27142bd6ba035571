import json

import numpy as np
import pytest
from mmdet3d.registry import DATASETS

from ctrl_plugin.datasets.transforms import collate_tracks
from ctrl_plugin.geometry import (
    expand_boxes,
    points_in_boxes_index,
    transform_points,
    world_to_ego_boxes,
)
from ctrl_plugin.geometry.transforms import invert_pose
from ctrl_plugin.sequences import write_sequence
from ctrl_plugin.structures import SequenceDetections, TrackSet
from ctrl_plugin.track_database import TrackDatabase, build_sequence_track_data, write_database
from ctrl_plugin.tracking import track_sequence
from tests.conftest import load_tool, make_frames


@pytest.fixture
def tracked(tmp_path):
    """A 12-frame sequence and a TrackSet made from its GT (as perfect detections)."""
    seq = write_sequence(tmp_path / 'seqs', 'tiny', make_frames(12), {})
    from ctrl_plugin.structures import FrameDetections
    dets = SequenceDetections('tiny', [FrameDetections(f.gt.bboxes_3d, [0.9], f.gt.labels)
                                       for f in seq.frames])
    ts = track_sequence(dets, seq.timestamps, seq.poses)
    (tmp_path / 'tracks').mkdir()
    ts.save(tmp_path / 'tracks' / 'tiny.npz')
    return tmp_path, seq, ts


def test_crops_are_in_the_reference_pose(tracked):
    _, seq, ts = tracked
    recs, gt, meta, stats = build_sequence_track_data(seq, ts, max_points=30, seed=1)
    (rec,) = recs
    assert meta['point_columns'][-1] == 'time_enc' and rec['points'].shape[1] == 6
    assert stats.points == len(rec['points']) and len(rec['proposals']) == 12
    # ≤ max_points per proposal, time encoding = 0.01 × frame
    counts = np.bincount(rec['point_frame'], minlength=12)
    assert counts.max() <= 30 and counts.min() > 0
    np.testing.assert_allclose(rec['points'][:, -1], 0.01 * rec['point_frame'], atol=1e-6)
    # moving a frame's crop back to that frame's ego pose puts it inside the expanded box
    ref = rec['ref_pose']
    for f in (0, 6, 11):
        sel = rec['point_frame'] == f
        back = transform_points(rec['points'][sel, :3].astype(np.float64),
                                invert_pose(seq.frames[f].ego2world) @ ref)
        box = world_to_ego_boxes(ts.tracks[0].boxes_world[[f]], seq.frames[f].ego2world)
        assert (points_in_boxes_index(back, expand_boxes(box, 2.01)) == 0).all()
    # the GT moved into the reference pose matches the proposals (perfect detections)
    write_database(str(tracked[0] / 'db.npz'), seq.name, recs, gt, meta)
    r = TrackDatabase(str(tracked[0] / 'db.npz')).record(0)
    np.testing.assert_allclose(r.gt_boxes[r.gt_frame == 0], r.proposals[:1], atol=1e-6)
    again, *_ = build_sequence_track_data(seq, ts, max_points=30, seed=1)
    np.testing.assert_array_equal(again[0]['points'], rec['points'])  # seeded


def test_tool_dataset_pipeline_and_collate(tracked):
    tmp, seq, ts = tracked
    tool = load_tool('create_track_data')
    out = tmp / 'trackdata'
    args = ['--seq-root', str(tmp / 'seqs'), '--tracks', str(tmp / 'tracks'), '--out', str(out),
            '--workers', '1', '--max-points', '64']
    assert tool.main(args) == 0
    manifest = json.loads((out / 'manifest.json').read_text())
    assert manifest['sequences'][0]['tracks'] == 1
    assert tool.main(args) == 0  # resumable: nothing rebuilt
    pipeline = [dict(type='TrackGlobalRotScaleTrans'), dict(type='TrackRandomFlip'),
                dict(type='TrackProposalJitter'), dict(type='AssignTrackTargets'),
                dict(type='PackTrackInputs')]
    ds = DATASETS.build(dict(type='TrackDataset', ann_file=str(out / 'manifest.json'),
                             pipeline=pipeline, repeat_factors={'Car': 3}))
    assert len(ds) == 3
    item = ds[0]
    inputs = item['inputs']
    assert inputs['points'].shape[1] == 6 and inputs['proposals'].shape == (12, 7)
    assert inputs['cls_target'].shape == (12,) and (inputs['assigned_gt'] >= 0).all()
    assert item['metas']['sequence_name'] == 'tiny'
    batch = collate_tracks([ds[0], ds[1]])
    n0 = len(ds[0]['inputs']['points'])
    assert batch['point_offset'].tolist()[:2] == [0, n0]
    assert batch['proposal_batch'].tolist() == [0] * 12 + [1] * 12
    # pieces, test mode without GT
    test_ds = DATASETS.build(dict(type='TrackDataset', ann_file=str(out / 'manifest.json'),
                                  test_mode=True, max_length=5,
                                  pipeline=[dict(type='PackTrackInputs')]))
    assert len(test_ds) == 3  # 12 proposals → 5 + 5 + 2
    raw = test_ds.get_data_info(2)
    assert 'gt_boxes' not in raw and raw['proposal_frame'].tolist() == [10, 11]
    assert set(np.unique(raw['point_frame'])) <= {10, 11}
    with pytest.raises(FileNotFoundError, match='manifest'):
        DATASETS.build(dict(type='TrackDataset', ann_file=str(tmp / 'nope.json')))


def test_unknown_trackset_sequence(tracked):
    _, seq, ts = tracked
    other = TrackSet('other', list(ts), ts.num_frames)
    with pytest.raises(ValueError, match='does not belong'):
        build_sequence_track_data(seq, other)


def test_empty_class_selection_is_a_clear_error(tiny_track_db, tmp_path):
    manifest, _ = tiny_track_db
    with pytest.raises(ValueError, match="no track of classes"):
        DATASETS.build(dict(type='TrackDataset', ann_file=str(manifest), min_observed=99))


def test_low_observed_tracks_are_sampled_as_negatives(tiny_track_db, tmp_path):
    """Tracks below ``min_observed`` are dropped, all kept (keep = 1) or a seeded fraction
    kept (keep = 0.5) in training; test mode keeps every track."""
    manifest, _ = tiny_track_db
    many = json.loads(manifest.read_text())
    entry = many['sequences'][0]
    many['sequences'] = [dict(entry, name=f'copy{i}') for i in range(20)]  # 60 tracks
    big = manifest.parent / 'many.json'
    big.write_text(json.dumps(many))

    def build(**kw):
        return DATASETS.build(dict(type='TrackDataset', ann_file=str(big), **kw))

    assert len(build()) == 60
    assert len(build(min_observed=99, low_observed_keep=1.0)) == 60
    assert len(build(min_observed=99, test_mode=True)) == 60  # inference loses no track
    half = [len(build(min_observed=99, low_observed_keep=0.5, sample_seed=s)) for s in (0, 1)]
    assert all(15 <= n <= 45 for n in half), half
    assert len(build(min_observed=99, low_observed_keep=0.5, sample_seed=0)) == half[0]
    with pytest.raises(ValueError, match='low_observed_keep'):
        build(low_observed_keep=1.5)
