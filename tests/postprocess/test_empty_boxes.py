"""Empty-box removal: counts per box of its own frame, removal, the registered adapter."""
import numpy as np
import pytest
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.geometry import ego_to_world_boxes
from ctrl_plugin.postprocess import EmptyBoxRemover, crop_track_points, remove_empty_boxes
from ctrl_plugin.structures import Track, TrackSet, TrackSource


def tracks_of(seq):
    """The tiny sequence's car (50 points per frame) and an empty box 20 m aside; the car's
    last box also moved 20 m away (empty)."""
    car = np.stack([ego_to_world_boxes(f.gt.bboxes_3d, f.ego2world)[0] for f in seq.frames])
    ghost = car + [0, -20.0, 0, 0, 0, 0, 0]
    car[-1, 1] += 20.0
    src = np.array([0, 1, 0, 2, 0], np.int8)
    return TrackSet(seq.name, [Track('car', 0, np.arange(5), car, np.full(5, 0.9), src),
                               Track('ghost', 2, np.arange(5), ghost, np.full(5, 0.3))], 5,
                    dict(stage='refined'))


def test_counts_and_crops_in_box_coordinates(tiny_sequence):
    _, seq = tiny_sequence
    crops = crop_track_points(tracks_of(seq), seq)
    np.testing.assert_array_equal(crops['car'].counts, [50, 50, 50, 50, 0])
    np.testing.assert_array_equal(crops['ghost'].counts, [0] * 5)
    # points were sampled within ±0.45 of each size around the box centre
    pts = crops['car'].points[0]
    assert pts.shape == (50, 3) and (np.abs(pts) <= 0.45 * np.array([4.5, 1.9, 1.6]) + 1e-4).all()
    # 1 m more height: the ground points (z = -0.1 in the ego frame) under the car join
    grown = crop_track_points(tracks_of(seq), seq, height_margin=1.0)
    assert (grown['car'].counts[:4] >= 50).all()
    with pytest.raises(ValueError, match='height_margin'):
        crop_track_points(tracks_of(seq), seq, height_margin=-1)


def test_remove_empty_boxes_keeps_everything_else(tiny_sequence):
    _, seq = tiny_sequence
    ts = tracks_of(seq)
    remover = TASK_UTILS.build(dict(type='EmptyBoxRemover', min_points=1))
    res = remover.run(ts, seq)
    assert [t.track_id for t in res.trackset] == ['car']       # the ghost had no point
    car = res.trackset.tracks[0]
    np.testing.assert_array_equal(car.frame_idx, [0, 1, 2, 3])
    np.testing.assert_array_equal(car.boxes_world, ts.tracks[0].boxes_world[:4])
    np.testing.assert_array_equal(car.source, [TrackSource.OBSERVED, TrackSource.FILLED, 0,
                                               TrackSource.EXTENDED_FORWARD])
    assert res.removed == {0: 1, 2: 5} and res.kept == {0: 4, 2: 0} and res.dropped_tracks == 1
    assert res.trackset.metainfo == dict(stage='refined', empty_removal_min_points=1)
    # min_points 0 keeps all; a plain call without the registry
    assert len(EmptyBoxRemover(min_points=0)(ts, seq)) == 2
    # a higher threshold
    assert len(EmptyBoxRemover(min_points=51)(ts, seq)) == 0


def test_bad_input_is_named(tiny_sequence):
    _, seq = tiny_sequence
    ts = tracks_of(seq)
    with pytest.raises(ValueError, match='min_points'):
        EmptyBoxRemover(min_points=-1)
    with pytest.raises(ValueError, match="no point counts for track 'car'"):
        remove_empty_boxes(ts, {})
    with pytest.raises(ValueError, match='point counts for 5 boxes'):
        remove_empty_boxes(ts, {'car': np.zeros(3), 'ghost': np.zeros(5)})
    other = TrackSet('other', ts.tracks, 5)
    with pytest.raises(ValueError, match="does not belong to sequence 'tiny'"):
        crop_track_points(other, seq)
    long = TrackSet('tiny', [Track('x', 0, [7], ts.tracks[0].boxes_world[:1], [0.5])])
    with pytest.raises(ValueError, match="sequence 'tiny' has 5 frames"):
        crop_track_points(long, seq)
