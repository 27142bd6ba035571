"""The tracker's grouped options: the same tracks whichever way they are given."""
import numpy as np
import pytest
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.structures import FrameDetections
from ctrl_plugin.tracking import (
    OFFLINE_SETTINGS,
    PAPER_SETTINGS,
    AssociationOptions,
    BidirectionalImmortalTracker,
    ExtensionOptions,
    FillingOptions,
    track_sequence,
)


def crowd(n_frames=40, seed=3):
    """Three classes crossing, with misses and clutter (ego frame = world frame)."""
    rng = np.random.default_rng(seed)
    frames = []
    for f in range(n_frames):
        boxes, labels = [], []
        for k, (label, v) in enumerate([(0, 12.0), (0, -8.0), (1, 1.3), (2, 5.0), (0, 30.0)]):
            if rng.random() < 0.8:
                boxes.append([v * 0.1 * f + rng.normal(0, 0.1), 4.0 * k, 0, 4.5, 1.9, 1.6,
                              0.0 if v > 0 else np.pi])
                labels.append(label)
        for _ in range(rng.integers(0, 3)):
            boxes.append([*rng.uniform(-40, 40, 2), 0, 0.8, 0.8, 1.7, 0.0])
            labels.append(1)
        frames.append(FrameDetections(np.array(boxes), rng.uniform(0.1, 1, len(boxes)),
                                      np.array(labels)))
    return frames


def tracks_of(tracker, frames):
    ts = track_sequence(frames, np.arange(len(frames)) * 0.1, [np.eye(4)] * len(frames),
                        tracker)
    return ts, [(t.track_id, t.label, t.frame_idx.tolist(), t.boxes_world.round(9).tolist(),
                 t.scores.round(9).tolist(), t.source.tolist()) for t in ts]


@pytest.mark.parametrize('flat', [{}, PAPER_SETTINGS,
                                  dict(fill_mode='predict', max_fill_gap=3, min_hits=2,
                                       nms_iou=0.5, extend_frames=4)])
def test_flat_grouped_and_registry_forms_give_the_same_tracks(flat):
    flat = dict(flat)
    min_hits = flat.pop('min_hits', 1)
    groups = {g: {k: v for k, v in flat.items() if k in cls.__dataclass_fields__}
              for g, cls in (('association', AssociationOptions), ('filling', FillingOptions),
                             ('extension', ExtensionOptions))}
    frames = crowd()
    ts_a, a = tracks_of(BidirectionalImmortalTracker(min_hits=min_hits, **flat), frames)
    _, b = tracks_of(BidirectionalImmortalTracker(min_hits=min_hits, **groups), frames)
    _, c = tracks_of(TASK_UTILS.build(dict(type='BidirectionalImmortalTracker',
                                           min_hits=min_hits, **flat)), frames)
    dataclasses = dict(association=AssociationOptions(**groups['association']),
                       filling=FillingOptions(**groups['filling']),
                       extension=ExtensionOptions(**groups['extension']))
    _, d = tracks_of(BidirectionalImmortalTracker(min_hits=min_hits, **dataclasses), frames)
    assert len(a) > 3 and a == b == c == d
    assert ts_a.metainfo['min_hits'] == min_hits
    assert ts_a.metainfo['fill_mode'] == flat.get('fill_mode', 'interpolate')


def test_named_settings_are_the_option_defaults():
    assert OFFLINE_SETTINGS['along_speeds'] == AssociationOptions().along_speeds
    assert OFFLINE_SETTINGS['extend_score_decay'] == ExtensionOptions().extend_score_decay
    assert OFFLINE_SETTINGS['fill_mode'] == FillingOptions().fill_mode
    tracker = BidirectionalImmortalTracker(**PAPER_SETTINGS)
    assert tracker.distance_round is False and tracker.extend_score_decay == 0.9


def test_bad_options_are_named():
    with pytest.raises(TypeError, match='fil_mode'):
        BidirectionalImmortalTracker(fil_mode='predict')
    with pytest.raises(TypeError, match='given twice'):
        BidirectionalImmortalTracker(fill_mode='predict', filling=dict(fill_mode='predict'))
    with pytest.raises(TypeError, match='wrong group'):
        BidirectionalImmortalTracker(filling=dict(match_threshold=0.2))
    with pytest.raises(ValueError, match='max_speeds'):
        BidirectionalImmortalTracker(max_speeds=(1.0, 2.0))
    with pytest.raises(ValueError, match='min_hits'):
        BidirectionalImmortalTracker(min_hits=0)
    with pytest.raises(AttributeError):
        _ = BidirectionalImmortalTracker().no_such_option
