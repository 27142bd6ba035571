"""Every reader names the file and field of bad input; each case asserts the error
type and that the message names what is wrong."""
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
from mmdet3d.registry import DATASETS

from ctrl_plugin.evaluation.functional.eval_set import (
    detections_eval_set,
    gt_eval_set,
    trackset_eval_set,
)
from ctrl_plugin.sequences import read_sequence, write_sequence
from ctrl_plugin.simulation import SimulatedDetector
from ctrl_plugin.structures import (
    FrameDetections,
    SequenceDetections,
    Track,
    TrackSet,
    check_detections_match,
)
from ctrl_plugin.track_database import TrackDatabase, build_sequence_track_data
from ctrl_plugin.tracking import BidirectionalImmortalTracker, track_sequence
from ctrl_plugin.utils.io import read_npz
from tests.conftest import load_tool, make_frames


def perfect_detections(seq, name=None):
    return SequenceDetections(name or seq.name, [FrameDetections(f.gt.bboxes_3d, [0.9],
                                                                 f.gt.labels)
                                                 for f in seq.frames],
                              timestamps=seq.timestamps)


# ---- sequence.pkl -------------------------------------------------------------------------
def edit_info(seq_dir, edit):
    path = Path(seq_dir) / 'sequence.pkl'
    content = pickle.loads(path.read_bytes())
    edit(content)
    path.write_bytes(pickle.dumps(content))


def test_truncated_sequence_pkl(tiny_sequence):
    root, _ = tiny_sequence
    info = root / 'tiny' / 'sequence.pkl'
    info.write_bytes(info.read_bytes()[:100])
    with pytest.raises(ValueError, match=r'sequence\.pkl: unreadable') as err:
        read_sequence(root / 'tiny')
    assert err.value.__cause__ is not None


@pytest.mark.parametrize('key, value, match', [
    ('timestamp', 'noon', r'data_list\[2\]\.timestamp: expected a number'),
    ('ego2global', None, r'data_list\[2\]\.ego2global: expected a 4x4'),
    ('ego2global', [[1, 0], [0, 1]], r'data_list\[2\]\.ego2global: expected a 4x4'),
    ('frame_idx', 2.5, r'data_list\[2\]\.frame_idx: expected an integer'),
])
def test_hand_edited_frame_values(tiny_sequence, key, value, match):
    root, _ = tiny_sequence
    edit_info(root / 'tiny', lambda c: c['data_list'][2].__setitem__(key, value))
    with pytest.raises(ValueError, match=match):
        read_sequence(root / 'tiny')


def test_point_file_truncated_at_a_row_boundary(tiny_sequence):
    root, seq = tiny_sequence
    path = Path(seq.point_path(1))
    raw = np.fromfile(path, np.float32).reshape(-1, 5)
    raw[: len(raw) // 2].tofile(path)   # half the rows: still a multiple of the columns
    again = read_sequence(root / 'tiny')
    with pytest.raises(ValueError, match=r'frames\[1\]\.lidar_points\.num_points: .* holds '
                                         r'125 points, 250 were written'):
        again.load_points(1)


# ---- detections <-> sequence --------------------------------------------------------------
def test_detections_of_another_version_of_the_sequence(tiny_sequence):
    _, seq = tiny_sequence
    det = perfect_detections(seq)
    det.timestamps = det.timestamps + 0.05
    with pytest.raises(ValueError, match=r'timestamps: frame 0 is at 0\.050000 s'):
        check_detections_match(det, seq.name, seq.timestamps, 'dets.npz')
    with pytest.raises(ValueError, match='4 frames, sequence .tiny. has 5'):
        check_detections_match(SequenceDetections('tiny', det.frames[:4]), seq.name,
                               seq.timestamps, 'dets.npz')
    with pytest.raises(ValueError, match=r'detections .tiny.: timestamps'):
        detections_eval_set([seq], [det])


def test_detection_timestamps_round_trip_and_track_tool(tiny_sequence, tmp_path):
    root, seq = tiny_sequence
    det = perfect_detections(seq)
    (tmp_path / 'dets').mkdir()
    det.save(tmp_path / 'dets' / 'tiny.npz')
    np.testing.assert_allclose(SequenceDetections.load(tmp_path / 'dets' / 'tiny.npz')
                               .timestamps, seq.timestamps)
    edit_info(root / 'tiny', lambda c: [f.__setitem__('timestamp', f['timestamp'] + 1.0)
                                        for f in c['data_list']])
    with pytest.raises(ValueError, match='timestamps: frame 0'):
        load_tool('track').main([str(tmp_path / 'dets'), '--seq-root', str(root), '--out',
                                 str(tmp_path / 'tracks'), '--workers', '1'])


def test_detection_arrays_of_different_lengths(tmp_path):
    path = tmp_path / 'd.npz'
    np.savez(path, sequence_name='s', num_frames=2, frame_idx=np.array([0, 1]),
             bbox_3d=np.ones((2, 7)), score=np.ones(3), label=np.zeros(2, np.int64),
             metainfo='{}')
    with pytest.raises(ValueError, match=f'{path}: score: 3 rows, frame_idx has 2'):
        SequenceDetections.load(path)


# ---- TrackSets <-> sequence ---------------------------------------------------------------
def test_trackset_frames_past_the_sequence_end(tiny_sequence):
    _, seq = tiny_sequence
    box = seq.frames[0].gt.bboxes_3d
    ts = TrackSet('tiny', [Track('a', 0, [3, 7], np.repeat(box, 2, 0), [0.5, 0.5])])
    with pytest.raises(ValueError, match="track 'a' has frame 7, sequence 'tiny' has 5"):
        trackset_eval_set([seq], [ts])
    with pytest.raises(ValueError, match='made for 9 frames'):
        trackset_eval_set([seq], [TrackSet('tiny', [], 9)])
    with pytest.raises(ValueError, match="track 'a' has frame 7"):
        build_sequence_track_data(seq, ts)


# ---- class order --------------------------------------------------------------------------
def test_class_order_is_mapped_by_name_in_every_gt_reader(tmp_path):
    frames = make_frames(6)
    seq = write_sequence(tmp_path / 'a', 'ord', frames, {})
    # the same GT, classes listed in another order: the car is label 2 there
    swapped = [f._replace(gt=f.gt.__class__(f.gt.bboxes_3d, [2], f.gt.track_ids,
                                            f.gt.num_lidar_pts)) for f in frames]
    other = write_sequence(tmp_path / 'b', 'ord', swapped,
                           dict(classes=['Cyclist', 'Pedestrian', 'Car']))
    assert other.gt_labels(0).tolist() == [0] == seq.gt_labels(0).tolist()
    np.testing.assert_array_equal(gt_eval_set([other]).labels, gt_eval_set([seq]).labels)
    ts = track_sequence(perfect_detections(seq), seq.timestamps, seq.poses)
    _, gt_a, *_ = build_sequence_track_data(seq, ts)
    _, gt_b, *_ = build_sequence_track_data(other, ts)
    np.testing.assert_array_equal(gt_a['labels'], gt_b['labels'])
    from ctrl_plugin.postprocess import gt_base_boxes
    from ctrl_plugin.postprocess.track_rescoring import track_labels
    assert gt_base_boxes(ts, other).keys() == gt_base_boxes(ts, seq).keys() != set()
    np.testing.assert_array_equal(track_labels(ts, other), track_labels(ts, seq))
    ds = DATASETS.build(dict(type='SequenceFrameDataset', data_root=str(tmp_path / 'b'),
                             test_mode=False))
    assert ds.get_data_info(0)['ann_info']['gt_labels_3d'].tolist() == [0]


# ---- npz, PandaSet, track databases -------------------------------------------------------
@pytest.mark.parametrize('damage', ['truncate', 'empty', 'text'])
def test_damaged_npz_is_named(tmp_path, damage):
    path = tmp_path / 'x.npz'
    np.savez(path, xyz=np.zeros((100, 3)))
    data = {'truncate': path.read_bytes()[:200], 'empty': b'', 'text': b'hello'}[damage]
    path.write_bytes(data)
    with pytest.raises(ValueError, match=f'PandaSet point file {path}: unreadable'):
        read_npz(path, ['xyz'], 'PandaSet point file')


def test_pandaset_damage_is_named(tmp_path):
    from ctrl_plugin.sequences import PandaSetReader
    from tests.conftest import PANDASET_DIR
    if not (PANDASET_DIR / 'poses.npz').is_file():
        pytest.skip('PandaSet sequence not available')
    copy = tmp_path / '002'
    shutil.copytree(PANDASET_DIR, copy)
    points = sorted((copy / 'points').glob('*.npz'))[3]
    points.write_bytes(points.read_bytes()[:1000])
    reader = PandaSetReader(copy)
    with pytest.raises(ValueError, match=f'PandaSet point file {points}: unreadable'):
        reader.read_frame(int(points.stem))
    (copy / 'poses.npz').write_bytes(b'')
    with pytest.raises(ValueError, match='PandaSet poses file .*poses.npz: unreadable'):
        PandaSetReader(copy)


def test_damaged_track_database_is_named(tiny_track_db):
    manifest, _ = tiny_track_db
    db = manifest.parent / 'tiny.npz'
    db.write_bytes(db.read_bytes()[:500])
    with pytest.raises(ValueError, match=f'track database {db}: unreadable'):
        TrackDatabase(db)


# ---- datasets and options -----------------------------------------------------------------
@pytest.mark.parametrize('kwargs, match', [
    (dict(repeat_factors={'Cyclst': 10}), r"repeat_factors: unknown class name\(s\) \['Cyclst'\]"),
    (dict(repeat_factors={'Cyclist': 0}), 'repeat counts must be integers >= 1'),
    (dict(classes=['Carr']), r"classes: unknown class name\(s\) \['Carr'\]"),
    (dict(num_point_columns=4), r'points have 6 columns .* expects num_point_columns=4'),
])
def test_track_dataset_options_are_checked(tiny_track_db, kwargs, match):
    manifest, _ = tiny_track_db
    with pytest.raises(ValueError, match=match):
        DATASETS.build(dict(type='TrackDataset', ann_file=str(manifest), **kwargs))


def test_per_class_extra_width_names_are_checked(tiny_sequence):
    _, seq = tiny_sequence
    ts = track_sequence(perfect_detections(seq), seq.timestamps, seq.poses)
    with pytest.raises(ValueError, match=r"extra_width: unknown class name\(s\) \['Carr'\]"):
        build_sequence_track_data(seq, ts, extra_width={'Carr': 3.0})
    with pytest.raises(ValueError, match='widths must be numbers >= 0'):
        build_sequence_track_data(seq, ts, extra_width={'Car': -1.0})


# ---- detector and tracker -----------------------------------------------------------------
def test_zero_point_frame_in_the_simulated_detector(tmp_path):
    frames = make_frames(8)
    frames[3] = frames[3]._replace(points=np.zeros((0, 5), np.float32))
    seq = write_sequence(tmp_path, 'zero', frames, {})
    det = SimulatedDetector().detect_sequence(seq)
    assert len(det) == 8 and det.timestamps is not None


def test_tracker_names_a_bad_pose():
    tracker = BidirectionalImmortalTracker()
    tracker.reset('seq')
    pose = np.eye(4)
    pose[0, 3] = np.nan
    with pytest.raises(ValueError, match='seq: frame 0: ego2world: pose contains NaN'):
        tracker.update(FrameDetections.empty(), 0.0, pose)
    tracker.update(FrameDetections.empty(), 0.0, np.eye(4))  # state unchanged by the error
    assert len(tracker.timestamps) == 1


def test_no_detections_in_any_frame_gives_no_tracks(tiny_sequence):
    _, seq = tiny_sequence
    empty = SequenceDetections('tiny', [FrameDetections.empty() for _ in seq.frames])
    assert len(track_sequence(empty, seq.timestamps, seq.poses)) == 0


@pytest.mark.parametrize('damage', ['truncate', 'empty'])
def test_evaluate_names_a_damaged_prediction_file(tiny_sequence, tmp_path, damage):
    from tests.conftest import load_tool
    root, seq = tiny_sequence
    pred = tmp_path / 'pred'
    pred.mkdir()
    dets = SimulatedDetector().detect_sequence(seq)
    dets.save(pred / f'{seq.name}.npz')
    path = pred / f'{seq.name}.npz'
    path.write_bytes(b'' if damage == 'empty' else path.read_bytes()[:100])
    with pytest.raises(ValueError, match=f'prediction file {path}: unreadable'):
        load_tool('evaluate', 'tools').main(['--gt', str(root), '--pred', str(pred)])


def test_gt_label_outside_the_class_list_is_refused(tiny_sequence):
    import mmengine
    root, seq = tiny_sequence
    info = Path(seq.root) / 'sequence.pkl'
    content = mmengine.load(str(info))
    content['data_list'][2]['instances'][0]['bbox_label_3d'] = 7
    mmengine.dump(content, str(info))
    with pytest.raises(ValueError, match=r'data_list\[2\]\.instances\[0\]\.bbox_label_3d: 7 is '
                       r'outside the sequence\'s 3 classes'):
        read_sequence(seq.root)
