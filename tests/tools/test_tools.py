"""The command-line tools, run in-process on small inputs."""
from pathlib import Path

import numpy as np
import pytest

from ctrl_plugin.sequences import read_sequence
from tests.conftest import load_tool
from tests.sequences.test_waymo_infos import write_waymo

TOOLS = Path(__file__).resolve().parents[2] / 'tools'


def test_convert_waymo_copy_skip_and_overwrite(tmp_path, capsys):
    info, velodyne = write_waymo(tmp_path)
    tool = load_tool('convert_sequences')
    out = tmp_path / 'out'
    args = ['waymo', str(info), '--points-dir', str(velodyne), '--out', str(out)]
    assert tool.main(args) == 0
    seq = read_sequence(out / 'ctx_a')
    assert len(seq) == 3 and str(out) in seq.point_path(0)  # copied into the output
    np.testing.assert_allclose(seq.load_points(1).shape, (64, 6))
    assert tool.main(args) == 0
    assert 'wrote 0 sequence(s)' in capsys.readouterr().out  # resumable: skips existing
    assert tool.main(args + ['--overwrite', '--no-copy-points']) == 0
    assert str(velodyne) in read_sequence(out / 'ctx_a').point_path(0)


def test_inspect_writes_table_and_png(tiny_sequence, tmp_path, capsys):
    root, _ = tiny_sequence
    tool = load_tool('inspect_sequences')
    assert tool.main([str(root), '--bev-dir', str(tmp_path / 'bev'), '--frames', '0', '4',
                      '--json', str(tmp_path / 's.json')]) == 0
    out = capsys.readouterr().out
    assert 'tiny' in out and 'Car' in out
    pngs = sorted(p.name for p in (tmp_path / 'bev').iterdir())
    assert pngs == ['tiny_000.png', 'tiny_004.png']
    assert (tmp_path / 'bev' / 'tiny_000.png').read_bytes()[:4] == b'\x89PNG'


def test_dataset_summary_tool(tiny_sequence, capsys):
    root, _ = tiny_sequence
    tool = load_tool('browse_dataset_summary')
    cfg = TOOLS.parent / 'configs' / 'smoke' / 'sequence_frames_smoke.py'
    assert tool.main([str(cfg), '--data-root', str(root), '--splits', 'test']) == 0
    assert 'test: 5 samples' in capsys.readouterr().out


def test_synth_simulate_evaluate_chain(tmp_path, capsys):
    synth = load_tool('synth')
    assert synth.main(['--preset', 'tiny', '--out', str(tmp_path / 'synth'), '--frames', '4',
                       '--workers', '1', '--splits', 'val']) == 0
    gt = tmp_path / 'synth' / 'tiny' / 'val'
    sim = load_tool('simulate_detections')
    assert sim.main([str(gt), '--out', str(tmp_path / 'dets')]) == 0
    ev = load_tool('evaluate')
    assert ev.main(['--gt', str(gt), '--pred', str(tmp_path / 'dets'), '--json',
                    str(tmp_path / 'e.json'), '--dump-npz', str(tmp_path / 'npz')]) == 0
    out = capsys.readouterr().out
    assert 'L2 APH' in out and 'Car' in out
    import json

    def no_nan(token):
        raise AssertionError(f'invalid JSON token {token}')
    flat = json.loads((tmp_path / 'e.json').read_text(), parse_constant=no_nan)
    assert 0.0 <= flat['Car/L1_3D_AP'] <= 1.0
    # the synthetic sequence of 4 frames has no cyclist: null, not a bare NaN token
    assert all(v is None or isinstance(v, float) for v in flat.values())
    assert ev.main(['--gt', str(gt), '--pred', str(tmp_path / 'dets'), '--mot-rules',
                    'motmetrics']) == 0
    # a prediction file of a sequence that is not in the GT: an error, or with --allow-extra
    # a warning naming it
    import shutil
    first = sorted((tmp_path / 'dets').glob('*.npz'))[0]
    shutil.copy(first, tmp_path / 'dets' / 'not_a_sequence.npz')
    with pytest.raises(ValueError, match='not_a_sequence'):
        ev.main(['--gt', str(gt), '--pred', str(tmp_path / 'dets')])
    assert ev.main(['--gt', str(gt), '--pred', str(tmp_path / 'dets'), '--allow-extra']) == 0
    assert 'not_a_sequence' in capsys.readouterr().out
    assert (tmp_path / 'npz' / 'gt.npz').is_file() and (tmp_path / 'npz' / 'pred.npz').is_file()


def test_rescore_tracks_fit_apply_crossfit(tmp_path, capsys):
    """The rescoring CLI: fit on tracks with GT, apply without GT, cross-fit the training
    tracks (each sequence rescored by a model that did not see it)."""
    from ctrl_plugin.sequences import write_sequence
    from ctrl_plugin.structures import FrameDetections, SequenceDetections, TrackSet
    from ctrl_plugin.tracking import track_sequence
    from tests.conftest import make_frames
    seqs, tracks = tmp_path / 'seqs', tmp_path / 'tracks'
    tracks.mkdir()
    for k in range(4):
        seq = write_sequence(seqs, f's{k}', make_frames(8, seed=k), {})
        # the car (a real track) and a far false positive with a similar score
        dets = SequenceDetections(seq.name, [FrameDetections(
            np.concatenate([f.gt.bboxes_3d, f.gt.bboxes_3d + [30, 0, 0, 0, 0, 0, 0]]),
            [0.7, 0.6], [0, 0]) for f in seq.frames])
        track_sequence(dets, seq.timestamps, seq.poses).save(tracks / f's{k}.npz')
    tool = load_tool('rescore_tracks')
    model = tmp_path / 'm.pkl'
    assert tool.main(['fit', str(tracks), '--seq-root', str(seqs), '--model', str(model)]) == 0
    assert tool.main(['apply', str(tracks), '--model', str(model), '--out',
                      str(tmp_path / 'out')]) == 0
    assert tool.main(['crossfit', str(tracks), '--seq-root', str(seqs), '--out',
                      str(tmp_path / 'cross'), '--folds', '2']) == 0
    out = capsys.readouterr().out
    assert '8 training tracks (4 real objects)' in out and '2 folds' in out
    for name in ('out', 'cross'):
        ts = TrackSet.load(tmp_path / name / 's0.npz')
        raw = TrackSet.load(tracks / 's0.npz')
        assert len(ts) == len(raw) == 2
        np.testing.assert_array_equal(ts.tracks[0].boxes_world, raw.tracks[0].boxes_world)
    with pytest.raises(SystemExit, match='folds'):
        tool.main(['crossfit', str(tracks), '--seq-root', str(seqs), '--out',
                   str(tmp_path / 'x'), '--folds', '9'])
    # crossfit --model also writes the model fit would write (the labels computed once)
    assert tool.main(['crossfit', str(tracks), '--seq-root', str(seqs), '--out',
                      str(tmp_path / 'cross2'), '--model', str(tmp_path / 'm2.pkl')]) == 0
    assert tool.main(['apply', str(tracks), '--model', str(tmp_path / 'm2.pkl'), '--out',
                      str(tmp_path / 'out2')]) == 0
    for a, b in zip(TrackSet.load(tmp_path / 'out' / 's1.npz'),
                    TrackSet.load(tmp_path / 'out2' / 's1.npz')):
        np.testing.assert_array_equal(a.scores, b.scores)


def test_track_refuses_detections_of_another_sequence(tiny_sequence, tmp_path):
    """A detection file copied under another sequence's name is not tracked with that
    sequence's poses."""
    from ctrl_plugin.structures import FrameDetections, SequenceDetections
    root, seq = tiny_sequence
    dets = tmp_path / 'dets'
    dets.mkdir()
    SequenceDetections('another_log', [FrameDetections(f.gt.bboxes_3d, [0.9], [0])
                                       for f in seq.frames]).save(dets / 'tiny.npz')
    with pytest.raises(ValueError, match="detections of sequence 'another_log', not of 'tiny'"):
        load_tool('track').main([str(dets), '--seq-root', str(root), '--out',
                                 str(tmp_path / 'tracks'), '--workers', '1'])
    assert not (tmp_path / 'tracks' / 'tiny.npz').exists()


def test_gt_classes_are_mapped_by_name(tmp_path):
    """A sequence whose metainfo lists its classes in another order is scored by class name;
    a GT label outside its class list is refused, naming the frame and instance."""
    import json

    from ctrl_plugin.sequences import write_sequence
    from ctrl_plugin.structures import FrameDetections, GTInstances, SequenceDetections
    from tests.conftest import make_frames
    frames = [f._replace(gt=GTInstances(f.gt.bboxes_3d, [1], f.gt.track_ids,
                                        f.gt.num_lidar_pts)) for f in make_frames()]
    seq = write_sequence(tmp_path / 'gt', 'tiny', frames,
                         dict(classes=['Pedestrian', 'Car', 'Cyclist']))
    dets = tmp_path / 'dets'
    dets.mkdir()
    SequenceDetections('tiny', [FrameDetections(f.gt.bboxes_3d, [0.9], [0])  # 0 = Car
                                for f in seq.frames]).save(dets / 'tiny.npz')
    ev = load_tool('evaluate')
    assert ev.main(['--gt', str(tmp_path / 'gt'), '--pred', str(dets), '--json',
                    str(tmp_path / 'e.json')]) == 0
    flat = json.loads((tmp_path / 'e.json').read_text())
    assert flat['Car/L1_3D_AP'] == pytest.approx(1.0) and flat['Pedestrian/L1_3D_AP'] is None
    bad = [f._replace(gt=GTInstances(f.gt.bboxes_3d, [5], f.gt.track_ids, f.gt.num_lidar_pts))
           for f in make_frames()]
    # a GT label outside the class list is refused when written (and when read), naming the
    # field; nothing is left on disk
    with pytest.raises(ValueError, match=r'data_list\[0\]\.instances\[0\]\.bbox_label_3d: '
                       r'5 is outside'):
        write_sequence(tmp_path / 'bad', 'tiny', bad, {})
    assert not (tmp_path / 'bad' / 'tiny').exists()
