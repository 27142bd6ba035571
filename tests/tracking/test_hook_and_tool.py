from types import SimpleNamespace

import numpy as np
import torch
from mmdet3d.registry import HOOKS
from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes
from mmengine.structures import InstanceData

from ctrl_plugin.sequences import write_sequence
from ctrl_plugin.simulation import SimulatedDetector
from ctrl_plugin.structures import TrackSet
from ctrl_plugin.tracking import BidirectionalImmortalTracker, track_sequence
from tests.conftest import load_tool, make_frames


def sample(seq, f, det):
    ds = Det3DDataSample(metainfo=dict(sequence_name=seq.name, frame_idx=f,
                                       timestamp=seq.frames[f].timestamp,
                                       ego2global=seq.frames[f].ego2world))
    pred = InstanceData()
    pred.bboxes_3d = LiDARInstance3DBoxes(torch.tensor(det.bboxes_3d, dtype=torch.float32))
    pred.scores_3d = torch.tensor(det.scores, dtype=torch.float32)
    pred.labels_3d = torch.tensor(det.labels)
    ds.pred_instances_3d = pred
    return ds


def test_hook_writes_the_library_result(tmp_path):
    seq = write_sequence(tmp_path / 'seqs', 'tiny', make_frames(12), {})
    dets = SimulatedDetector(seed=1).detect_sequence(seq)
    hook = HOOKS.build(dict(type='BidirectionalTrackingHook',
                            tracker=dict(type='BidirectionalImmortalTracker', extend_frames=3)))
    runner = SimpleNamespace(work_dir=str(tmp_path / 'work'))
    hook.before_test_epoch(runner)
    order = list(range(12))[::-1]  # any order, in batches of 3
    for b in range(0, 12, 3):
        hook.after_test_iter(runner, b, None, [sample(seq, f, dets.frames[f])
                                               for f in order[b:b + 3]])
    hook.after_test_epoch(runner)
    written = TrackSet.load(tmp_path / 'work' / 'tracks' / 'tiny.npz')
    # float32 round trip of the boxes in the data samples, as a real predict loop has
    dets32 = [type(d)(d.bboxes_3d.astype(np.float32), d.scores.astype(np.float32), d.labels)
              for d in dets.frames]
    expected = track_sequence(dets32, seq.timestamps, seq.poses,
                              BidirectionalImmortalTracker(extend_frames=3), 'tiny')
    assert len(written) == len(expected) > 0
    for a, b in zip(written, expected):
        np.testing.assert_array_equal(a.frame_idx, b.frame_idx)
        np.testing.assert_allclose(a.boxes_world, b.boxes_world, atol=1e-5)
        np.testing.assert_array_equal(a.source, b.source)


def test_track_tool_resumable(tmp_path, capsys):
    seq = write_sequence(tmp_path / 'seqs', 'tiny', make_frames(8), {})
    (tmp_path / 'dets').mkdir()
    SimulatedDetector().detect_sequence(seq).save(tmp_path / 'dets' / 'tiny.npz')
    tool = load_tool('track')
    args = [str(tmp_path / 'dets'), '--seq-root', str(tmp_path / 'seqs'), '--out',
            str(tmp_path / 'tracks'), '--workers', '1']
    assert tool.main(args) == 0
    ts = TrackSet.load(tmp_path / 'tracks' / 'tiny.npz')
    assert ts.num_frames == 8 and len(ts) >= 1
    assert tool.main(args) == 0
    assert '0 sequence(s) to do, 1 up to date' in capsys.readouterr().out
    # other settings: the output is redone, and the tool says so
    assert tool.main(args + ['--settings', 'paper']) == 0
    out = capsys.readouterr().out
    assert '1 sequence(s) to do, 0 up to date' in out and 'tiny: made before from other' in out
    assert TrackSet.load(tmp_path / 'tracks' / 'tiny.npz').metainfo['distance_round'] is False
