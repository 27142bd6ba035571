"""The stage tools' keyed resume: kept when current, redone (and named) when settings change."""
import argparse

import numpy as np

from ctrl_plugin.tracking import track_sequence
from tests.conftest import REPO, load_tool
from tests.tracking.test_tracker import frames_with


def test_smooth_tracks_keeps_current_outputs_and_redoes_changed_ones(tmp_path, capsys):
    (tmp_path / 'tracks').mkdir()
    frames = frames_with(set(range(0, 30)), 30)
    ts = track_sequence(frames, np.arange(30) * 0.1, [np.eye(4)] * 30, sequence_name='seq')
    ts.save(tmp_path / 'tracks' / 'seq.npz')
    tool = load_tool('smooth_tracks')
    args = [str(tmp_path / 'tracks'), '--out', str(tmp_path / 'smooth')]
    assert tool.main(args + ['--window', '5']) == 0
    assert tool.main(args + ['--window', '5']) == 0
    assert '0 sequence(s) to do, 1 up to date' in capsys.readouterr().out
    assert tool.main(args + ['--window', '3']) == 0
    out = capsys.readouterr().out
    assert '1 sequence(s) to do' in out and 'seq: made before from other settings' in out
    # the input changed (a new TrackSet): redone too
    track_sequence(frames[:20] + [frames[0].empty()] * 10, np.arange(30) * 0.1,
                   [np.eye(4)] * 30, sequence_name='seq').save(tmp_path / 'tracks' / 'seq.npz')
    assert tool.main(args + ['--window', '3']) == 0
    assert 'seq: made before from other settings or inputs: redone' in capsys.readouterr().out


def test_postprocess_steps_by_short_name_take_every_configured_step_of_the_type():
    tool = load_tool('postprocess')
    # the FSD chain's config: empty-box removal, then one heading step per class
    cfg = str(REPO / 'configs/autolabel/autolabel_synthetic_fsd.py')
    steps = tool.load_steps(argparse.Namespace(config=cfg, steps='motion'))
    assert [(s['type'], s['classes']) for s in steps] == [('HeadingFromMotion', ['Pedestrian']),
                                                           ('HeadingFromMotion', ['Cyclist'])]
    assert steps[0]['turn_axis'] is True and 'turn_axis' not in steps[1]
    both = tool.load_steps(argparse.Namespace(config=cfg, steps='empty,motion'))
    assert [s['type'] for s in both] == ['EmptyBoxRemover'] + ['HeadingFromMotion'] * 2
    # without --config: the steps' defaults, one per name
    assert tool.load_steps(argparse.Namespace(config=None, steps='motion')) == [
        dict(type='HeadingFromMotion')]
