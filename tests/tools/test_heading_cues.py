"""tools/analysis_tools/heading_cues.py: the ego-on-the-left rule, heading errors, nearest
matches, GT speeds, and the table of a written sequence with detections (split by motion)."""
import math

import numpy as np

from ctrl_plugin.sequences import write_sequence

from ..conftest import load_tool, make_frames


def test_ego_on_left_golden_and_rotation_invariant():
    tool = load_tool('heading_cues', 'tools')
    boxes = np.array([[0.0, -5.0, 0.0, 4.0, 2.0, 1.5, 0.0],       # right of ego, heading +x
                      [0.0, 5.0, 0.0, 4.0, 2.0, 1.5, 0.0],        # left of ego, heading +x
                      [0.0, 5.0, 0.0, 4.0, 2.0, 1.5, math.pi],    # left of ego, heading −x
                      [10.0, 0.0, 0.0, 4.0, 2.0, 1.5, math.pi / 2]])
    assert tool.ego_on_left(boxes).tolist() == [True, False, True, True]
    # a rotation of the scene about the ego keeps the rule; a mirror (y → −y) inverts it
    for a in (0.3, 2.0, -2.9):
        c, s = math.cos(a), math.sin(a)
        rot = boxes.copy()
        rot[:, 0], rot[:, 1] = c * boxes[:, 0] - s * boxes[:, 1], s * boxes[:, 0] + c * boxes[:, 1]
        rot[:, 6] += a
        assert tool.ego_on_left(rot).tolist() == [True, False, True, True]
    mirror = boxes * np.array([1, -1, 1, 1, 1, 1, -1])
    assert tool.ego_on_left(mirror).tolist() == [False, True, False, False]


def test_heading_error_and_nearest_matches():
    tool = load_tool('heading_cues', 'tools')
    np.testing.assert_allclose(tool.heading_error(np.array([0.1, 3.0, -3.0, 7.0]),
                                                  np.array([-0.1, -3.0, 3.0, 0.0])),
                               [0.2, 2 * math.pi - 6.0, 2 * math.pi - 6.0, 7.0 - 2 * math.pi],
                               atol=1e-12)
    det = np.array([[0.0, 0.0, 0, 1, 1, 1, 0], [5.0, 0.2, 0, 1, 1, 1, 0]])
    gt = np.array([[0.3, 0.0, 0, 1, 1, 1, 0], [5.0, 0.0, 0, 1, 1, 1, 0],
                   [9.0, 0.0, 0, 1, 1, 1, 0]])
    assert tool.nearest_matches(det, gt, 0.5).tolist() == [0, 1, -1]
    assert tool.nearest_matches(det[:0], gt, 0.5).tolist() == [-1, -1, -1]
    assert tool.nearest_matches(det, gt[:0], 0.5).tolist() == []


def test_near_axis_golden():
    tool = load_tool('heading_cues', 'tools')
    deg = np.radians([0.0, 9.0, 11.0, 45.0, 85.0, 95.0, -179.0, 270.0, -100.5])
    assert tool.near_axis(deg).tolist() == [True, True, False, False, True, True, True, True,
                                            False]
    rng = np.random.default_rng(0).uniform(-math.pi, math.pi, 200_000)
    assert abs(tool.near_axis(rng).mean() - 2 / 9) < 0.005    # uniform: 4 · 20° / 360°


def test_table_of_a_sequence_with_detections(tiny_sequence, tmp_path, capsys):
    tool = load_tool('heading_cues', 'tools')
    root, seq = tiny_sequence
    gt = np.stack([f.gt.bboxes_3d[0] for f in seq.frames])
    boxes = gt.copy()
    boxes[:2, 6] += math.pi                    # two of five turned by π
    det_dir = tmp_path / 'dets'
    det_dir.mkdir()
    np.savez(det_dir / 'tiny.npz', frame_idx=np.arange(5), bbox_3d=boxes,
             score=np.full(5, 0.9), label=np.zeros(5, np.int64))
    assert tool.main(['--seq-root', str(root), '--detections', str(det_dir)]) == 0
    out = capsys.readouterr().out.splitlines()
    car = next(line for line in out if line.startswith('Car')).split()
    # 5 GT boxes, the car drives beside the ego with the ego on its right; 5 matched,
    # 60 % right, 0 % sideways, 40 % turned, weight (3 · 1 + 2 · 0) / 5; its ego-frame
    # heading 0.1 − 0.05 i rad stays within 10° of +x (axis 100 %)
    assert car[1:] == ['5', '0.0', '100.0', '5', '60.0', '0.0', '40.0', '0.600', '100.0', '60.0']
    # a sequence without its detections file: a clear error, exit 2
    (det_dir / 'tiny.npz').unlink()
    assert tool.main(['--seq-root', str(root), '--detections', str(det_dir)]) == 2
    assert 'no detections for tiny' in capsys.readouterr().err


def test_gt_speeds_world_frame_and_short_tracks():
    tool = load_tool('heading_cues', 'tools')
    frames = make_frames(12)          # a car at 10 m/s (world) past an ego moving 2 m/frame
    speeds = tool.gt_speeds(frames)
    np.testing.assert_allclose(np.concatenate(speeds), 10.0, atol=1e-9)
    # a 0.4 s track spans under half the 1 s window: no speed; with a 0.4 s window it has one
    assert np.isnan(np.concatenate(tool.gt_speeds(frames[:5]))).all()
    np.testing.assert_allclose(np.concatenate(tool.gt_speeds(frames[:5], window=0.4)), 10.0,
                               atol=1e-9)
    assert tool.gt_speeds([frames[0]._replace(gt=None)]) == [None]


def test_table_split_moving_and_standing(tmp_path, capsys):
    tool = load_tool('heading_cues', 'tools')
    write_sequence(tmp_path / 'seqs', 'tiny', make_frames(12),
                   dict(source='test', point_columns=['x', 'y', 'z', 'intensity', 't']))
    root = str(tmp_path / 'seqs')
    for thr, moving, standing in ((5.0, '12', '0'), (20.0, '0', '12')):
        assert tool.main(['--seq-root', root, '--moving-speed', str(thr)]) == 0
        out = capsys.readouterr().out.splitlines()
        assert f'moving: ≥ {thr} m/s' in out[0]
        assert next(r for r in out if r.startswith('Car moving')).split()[2] == moving
        assert next(r for r in out if r.startswith('Car standing')).split()[2] == standing
    for bad in ('-1', 'nan'):
        assert tool.main(['--seq-root', root, '--moving-speed', bad]) == 2
        assert '--moving-speed must be' in capsys.readouterr().err


def test_trackset_detections_read_in_the_ego_frame(tiny_sequence, tmp_path, capsys):
    from ctrl_plugin.geometry import ego_to_world_boxes
    from ctrl_plugin.structures import Track, TrackSet
    tool = load_tool('heading_cues', 'tools')
    root, seq = tiny_sequence
    world = np.stack([ego_to_world_boxes(f.gt.bboxes_3d, f.ego2world)[0] for f in seq.frames])
    world[:2, 6] += math.pi                    # two of five turned by π, as above
    det_dir = tmp_path / 'final'
    det_dir.mkdir()
    TrackSet('tiny', [Track('a', 0, np.arange(5), world, np.full(5, 0.9))], 5).save(
        det_dir / 'tiny.npz')
    det = tool.load_detections(str(det_dir / 'tiny.npz'), seq)
    np.testing.assert_allclose(det['bbox_3d'][2:], np.stack([f.gt.bboxes_3d[0]
                                                             for f in seq.frames])[2:], atol=1e-9)
    assert tool.main(['--seq-root', str(root), '--detections', str(det_dir)]) == 0
    car = next(r for r in capsys.readouterr().out.splitlines() if r.startswith('Car')).split()
    assert car[1:] == ['5', '0.0', '100.0', '5', '60.0', '0.0', '40.0', '0.600', '100.0', '60.0']
