import numpy as np
import pytest

from ctrl_plugin.structures import Track, TrackSet, TrackSource


def make_track(tid='a', frames=(0, 1, 2), label=0):
    n = len(frames)
    boxes = np.c_[np.arange(n, dtype=float), np.zeros((n, 2)), np.full((n, 3), 2.0), np.zeros(n)]
    return Track(tid, label, list(frames), boxes, np.linspace(0.9, 0.5, n),
                 [TrackSource.OBSERVED] * n)


def test_trackset_round_trip(tmp_path):
    ts = TrackSet('seq', [make_track('a', (0, 1, 2)), make_track(7, (1, 3), 2)], num_frames=5,
                  metainfo=dict(tracker='test', classes=('Car',)))
    ts.save(tmp_path / 'seq.npz')
    back = TrackSet.load(tmp_path / 'seq.npz')
    assert back.sequence_name == 'seq' and back.num_frames == 5
    assert [t.track_id for t in back] == ['a', '7']
    for t0, t1 in zip(ts, back):
        np.testing.assert_array_equal(t0.frame_idx, t1.frame_idx)
        np.testing.assert_allclose(t0.boxes_world, t1.boxes_world)
        np.testing.assert_allclose(t0.scores, t1.scores)
        np.testing.assert_array_equal(t0.source, t1.source)
    assert back.metainfo['classes'] == ['Car']


def test_by_frame_flattening():
    ts = TrackSet('seq', [make_track('a', (0, 1, 2)), make_track('b', (1, 3))])
    frames = ts.by_frame()
    assert sorted(frames) == [0, 1, 2, 3]
    assert sorted(frames[1].track_ids.tolist()) == ['a', 'b']
    assert frames[3].boxes_world.shape == (1, 7)


def test_empty_trackset_round_trip(tmp_path):
    TrackSet('empty').save(tmp_path / 'e.npz')
    back = TrackSet.load(tmp_path / 'e.npz')
    assert len(back) == 0 and back.by_frame() == {}


@pytest.mark.parametrize('kwargs,match', [
    (dict(frame_idx=[0, 2, 1]), 'frame_idx'),
    (dict(frame_idx=[0, 1, 1]), 'frame_idx'),
    (dict(scores=[0.5, 0.5]), 'scores'),
    (dict(boxes_nan=True), 'boxes_world'),
    (dict(size_zero=True), 'non-positive size'),
    (dict(source=[0, 1, 9]), 'source'),
])
def test_track_invariants(kwargs, match):
    frames = kwargs.get('frame_idx', [0, 1, 2])
    boxes = np.c_[np.zeros((3, 3)), np.ones((3, 3)), np.zeros(3)]
    if kwargs.get('boxes_nan'):
        boxes[1, 0] = np.nan
    if kwargs.get('size_zero'):
        boxes[2, 4] = 0.0
    with pytest.raises(ValueError, match=match):
        Track('t', 0, frames, boxes, kwargs.get('scores', [1.0, 1.0, 1.0]),
              kwargs.get('source', [0, 0, 0]))


def test_trackset_duplicate_ids_and_frame_bounds():
    with pytest.raises(ValueError, match='duplicate'):
        TrackSet('s', [make_track('a'), make_track('a')])
    with pytest.raises(ValueError, match='num_frames'):
        TrackSet('s', [make_track('a', (0, 5))], num_frames=5)


def test_load_errors_name_file(tmp_path):
    with pytest.raises(FileNotFoundError, match='missing.npz'):
        TrackSet.load(tmp_path / 'missing.npz')
    np.savez(tmp_path / 'bad.npz', offsets=np.zeros(1))
    with pytest.raises(ValueError, match='bad.npz'):
        TrackSet.load(tmp_path / 'bad.npz')


def test_unreadable_or_inconsistent_trackset_files_are_named(tmp_path):
    import numpy as np
    import pytest

    from ctrl_plugin.structures import Track, TrackSet
    bad = tmp_path / 'zero.npz'
    bad.write_bytes(b'')
    with pytest.raises(ValueError, match=f'trackset file {bad}: unreadable'):
        TrackSet.load(bad)
    ts = TrackSet('s', [Track('a', 0, [0, 1], np.tile([1.0, 2, 0, 4, 2, 1.5, 0], (2, 1)),
                              [0.5, 0.6])], 3)
    good = tmp_path / 'good.npz'
    ts.save(good)
    cut = tmp_path / 'cut.npz'
    cut.write_bytes(good.read_bytes()[:200])
    with pytest.raises(ValueError, match=f'trackset file {cut}'):
        TrackSet.load(cut)
    data = dict(np.load(good))
    data['offsets'] = np.array([0, 5])
    np.savez(tmp_path / 'offsets.npz', **data)
    with pytest.raises(ValueError, match='offsets: expected 2 non-decreasing values from 0 '
                                         'to 2'):
        TrackSet.load(tmp_path / 'offsets.npz')


def test_unreadable_detections_file_is_named(tmp_path):
    import pytest

    from ctrl_plugin.structures import SequenceDetections
    bad = tmp_path / 'd.npz'
    bad.write_bytes(b'PK\x03\x04garbage')
    with pytest.raises(ValueError, match=f'detections file {bad}: unreadable'):
        SequenceDetections.load(bad)
