"""tools/dataset_converters/create_track_data.py reruns: finished databases are recognised without
a manifest (a
SIGKILL before the end), other options or a changed TrackSet redo that database and say so."""
import json

import numpy as np
import pytest

from ctrl_plugin.sequences import write_sequence
from ctrl_plugin.structures import FrameDetections, SequenceDetections
from ctrl_plugin.tracking import track_sequence
from tests.conftest import load_tool, make_frames


@pytest.fixture
def two_sequences(tmp_path):
    (tmp_path / 'tracks').mkdir()
    for name, seed in (('a', 0), ('b', 1)):
        seq = write_sequence(tmp_path / 'seqs', name, make_frames(6, seed=seed), {})
        det = SequenceDetections(name, [FrameDetections(f.gt.bboxes_3d, [0.9], f.gt.labels)
                                        for f in seq.frames])
        track_sequence(det, seq.timestamps, seq.poses).save(tmp_path / 'tracks' / f'{name}.npz')
    return tmp_path


def test_reruns(two_sequences, capsys):
    tmp = two_sequences
    out = tmp / 'db'
    args = ['--seq-root', str(tmp / 'seqs'), '--tracks', str(tmp / 'tracks'), '--out', str(out),
            '--workers', '1', '--max-points', '32']
    ctd = load_tool('create_track_data')
    assert ctd.main(args) == 0
    first = json.loads((out / 'manifest.json').read_text())
    assert [e['name'] for e in first['sequences']] == ['a', 'b']
    stamp = (out / 'a.npz').stat().st_mtime_ns
    # killed before the manifest was written: the databases are recognised from themselves
    (out / 'manifest.json').unlink()
    capsys.readouterr()
    assert ctd.main(args) == 0
    assert '0 sequence(s) to do, 2 up to date' in capsys.readouterr().out
    assert json.loads((out / 'manifest.json').read_text())['sequences'] == first['sequences']
    assert (out / 'a.npz').stat().st_mtime_ns == stamp
    # a corrupt manifest is rewritten from the databases
    (out / 'manifest.json').write_text('{"sequences": [')
    assert ctd.main(args) == 0
    assert json.loads((out / 'manifest.json').read_text())['sequences'] == first['sequences']
    # other options: both databases are redone, and the tool names them
    other = [a if a != '32' else '16' for a in args]
    capsys.readouterr()
    assert ctd.main(other) == 0
    said = capsys.readouterr().out
    assert '2 sequence(s) to do, 0 up to date' in said
    assert 'a: made before from other settings or inputs: redone' in said
    with np.load(out / 'a.npz') as data:
        assert json.loads(str(data['meta']))['build_options']['max_points'] == 16
    assert ctd.main(other + ['--overwrite']) == 0
    # a changed TrackSet: only that sequence is rebuilt
    from ctrl_plugin.structures import TrackSet
    ts = TrackSet.load(tmp / 'tracks' / 'b.npz')
    TrackSet('b', ts.tracks[:0], ts.num_frames).save(tmp / 'tracks' / 'b.npz')
    capsys.readouterr()
    assert ctd.main(other) == 0
    assert '1 sequence(s) to do, 1 up to date' in capsys.readouterr().out
    entries = {e['name']: e for e in json.loads((out / 'manifest.json').read_text())['sequences']}
    assert entries['b']['tracks'] == 0 and entries['a']['tracks'] == 1
