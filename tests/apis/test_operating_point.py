"""Labels at an operating point: chosen on a labelled run (best MOTA per class), stored as
JSON, applied to the exports of later runs (with or without GT); the full set kept."""
import json
import os
import pickle

import numpy as np
import pytest

from ctrl_plugin.apis import AutoLabeler
from ctrl_plugin.apis.autolabel.operating_point import (
    apply_operating_point,
    read_operating_point,
)
from ctrl_plugin.sequences import read_sequence
from ctrl_plugin.structures import Track, TrackSet
from tests.apis.test_autolabel import config


def test_apply_drops_low_boxes_per_class():
    ts = TrackSet('s', [Track('a', 0, [0, 1, 2], np.zeros((3, 7)) + [0, 0, 0, 4, 2, 1.5, 0],
                              [0.9, 0.3, 0.6]),
                        Track('b', 1, [0, 1], np.zeros((2, 7)) + [5, 0, 0, 1, 1, 1.7, 0],
                              [0.2, 0.1])], 3)
    out = apply_operating_point(ts, {'Car': 0.5, 'Pedestrian': 0.3})
    assert [t.track_id for t in out] == ['a']  # b has no box left
    np.testing.assert_array_equal(out.tracks[0].frame_idx, [0, 2])
    assert out.metainfo['operating_point'] == {'Car': 0.5, 'Pedestrian': 0.3}
    assert apply_operating_point(ts, None) is ts


def test_malformed_operating_point_is_named(tmp_path):
    path = tmp_path / 'op.json'
    path.write_text('{"thresholds": {"Car": 1.5}}')
    with pytest.raises(ValueError, match=f'operating point {path}: thresholds'):
        read_operating_point(str(path))
    path.write_text('[1]')
    with pytest.raises(ValueError, match='missing "thresholds"'):
        read_operating_point(str(path))


def test_chosen_with_gt_then_applied_without(tiny_root, smoke_checkpoint, tmp_path):
    op = tmp_path / 'models' / 'operating_point.json'
    cfg = config(smoke_checkpoint)
    cfg['postprocess'] = [dict(type='EmptyBoxRemover', min_points=1)]
    cfg['export'] = dict(operating_point=str(op))
    out = tmp_path / 'val'
    res = AutoLabeler(cfg).run(str(tiny_root), str(out))
    assert not res.errors and op.is_file()
    point = json.loads(op.read_text())
    assert point['metric'] == 'best MOTA' and set(point['thresholds']) == {
        'Car', 'Pedestrian', 'Cyclist'}
    assert point['chosen_on']['seq_root'] == str(tiny_root)
    names = sorted(os.listdir(tiny_root))
    for name in names:
        final = TrackSet.load(out / 'final' / f'{name}.npz')  # the full set
        labels = read_sequence(out / 'labels' / name)
        info = pickle.loads((out / 'labels' / name / 'sequence.pkl').read_bytes())
        exported = [i for f in info['data_list'] for i in f['instances']]
        classes = ('Car', 'Pedestrian', 'Cyclist')
        assert all(i['score'] >= point['thresholds'][classes[i['bbox_label_3d']]]
                   for i in exported)
        expected = sum(len(t) for t in apply_operating_point(final, point['thresholds']))
        assert sum(len(f.gt) for f in labels.frames) == expected
        assert labels.metainfo['provenance']['operating_point']['thresholds'] == point[
            'thresholds']
    infos = pickle.loads((out / 'infos.pkl').read_bytes())
    everything = pickle.loads((out / 'infos_all.pkl').read_bytes())
    count = lambda d: sum(len(f['instances']) for f in d['data_list'])  # noqa: E731
    assert count(everything) == sum(len(t) for n in names
                                    for t in TrackSet.load(out / 'final' / f'{n}.npz'))
    assert count(infos) <= count(everything)
    assert 'Operating point (best MOTA' in (out / 'report.md').read_text()
    # a later run reads it (it is not chosen again): same thresholds in its report
    again = AutoLabeler(cfg).run(str(tiny_root), str(tmp_path / 'test'))
    assert not again.errors and json.loads(op.read_text()) == point
    assert 'Operating point (best MOTA' in (tmp_path / 'test' / 'report.md').read_text()
