"""The stage tools' keyed resume: kept when current, redone (and named) when settings change."""
import numpy as np

from ctrl_plugin.tracking import track_sequence
from tests.conftest import load_tool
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
