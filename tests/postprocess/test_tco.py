"""TCO: registration recovers known transforms, noisy boxes of one rigid shape get closer
to the truth, edge cases; the registered TrackCoherenceOptimizer on a written sequence."""
import math

import numpy as np
import pytest
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.geometry import iou_3d, world_to_ego_boxes, yaw_pose
from ctrl_plugin.postprocess import (
    TCOSettings,
    TrackCoherenceOptimizer,
    gt_base_boxes,
    optimize_track_coherence,
    register_shapes,
)
from ctrl_plugin.postprocess.box_points import to_box_frame
from ctrl_plugin.sequences import FrameData, write_sequence
from ctrl_plugin.structures import GTInstances, Track, TrackSet
from tests.conftest import load_tool


def car_shape(n=600, seed=0):
    """Points on a car-like rigid surface in its box frame (4.6 × 1.9 × 1.6 m, centre
    origin): the body's sides and top, and a cabin on its rear half (an asymmetric shape)."""
    rng = np.random.default_rng(seed)
    length, w, h = 4.6, 1.9, 1.6
    pts = []
    side = rng.uniform([-length / 2, -h / 2], [length / 2, 0.0], (n // 3, 2))
    pts.append(np.c_[side[:, 0], np.full(len(side), w / 2), side[:, 1]])       # left side
    front = rng.uniform([-w / 2, -h / 2], [w / 2, 0.0], (n // 6, 2))
    pts.append(np.c_[np.full(len(front), length / 2), front[:, 0], front[:, 1]])     # front
    top = rng.uniform([-length / 2, -w / 2], [length / 2, w / 2], (n // 4, 2))
    pts.append(np.c_[top, np.zeros(len(top))])                                 # hood/roof
    cab = rng.uniform([-length / 2, -w / 2 + 0.2], [0.0, w / 2 - 0.2], (n // 4, 2))
    pts.append(np.c_[cab, np.full(len(cab), h / 2 - 0.05)])                    # cabin roof
    cab_side = rng.uniform([-length / 2, 0.0], [0.0, h / 2 - 0.05], (n // 6, 2))
    pts.append(np.c_[cab_side[:, 0], np.full(len(cab_side), w / 2 - 0.2), cab_side[:, 1]])
    return np.concatenate(pts)


def place(shape, box):
    c, s = math.cos(box[6]), math.sin(box[6])
    xy = shape[:, :2] @ np.array([[c, -s], [s, c]]).T
    return np.c_[xy + box[:2], shape[:, 2] + box[2] + box[5] / 2]


def true_and_noisy_boxes(n=30, seed=1):
    rng = np.random.default_rng(seed)
    truth = np.array([[10.0 + 1.2 * i, 2.0 + 0.1 * i, 0.0, 4.6, 1.9, 1.6, 0.08]
                      for i in range(n)])
    noisy = truth.copy()
    noisy[:, :2] += rng.normal(0, 0.25, (n, 2))
    noisy[:, 2] += rng.normal(0, 0.05, n)
    noisy[:, 3:6] *= rng.uniform(0.9, 1.1, (n, 3))
    noisy[:, 6] += rng.normal(0, 0.04, n)
    return truth, noisy


def shapes_for(truth, boxes, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for t, b in zip(truth, boxes):   # a new sample of the same surface each frame, 1 cm noise
        pts = place(car_shape(seed=int(rng.integers(1e6))), t)
        out.append(to_box_frame(pts + rng.normal(0, 0.01, pts.shape), b))
    return out


def test_registration_recovers_a_known_rigid_transform():
    import open3d as o3d
    shape = car_shape()
    angle, shift = 0.1, np.array([0.3, -0.2, 0.05])
    T = np.eye(4)
    T[:3, :3] = [[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0],
                 [0, 0, 1]]
    T[:3, 3] = shift
    moved = shape @ T[:3, :3].T + T[:3, 3]
    clouds = [o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p)) for p in (shape, moved,
                                                                                shape)]
    poses = register_shapes(clouds, 0, TCOSettings(k=2))
    np.testing.assert_allclose(poses[0], np.eye(4), atol=1e-9)
    np.testing.assert_allclose(poses[1], np.linalg.inv(T), atol=1e-3)   # M_1 P_1 = P_0
    np.testing.assert_allclose(poses[2], np.eye(4), atol=1e-3)


def box_errors(boxes, truth):
    return (np.linalg.norm(boxes[:, :2] - truth[:, :2], axis=1).mean(),
            float(np.mean(iou_3d(boxes, truth, aligned=True))))


def test_noisy_boxes_of_one_rigid_shape_come_closer_to_the_truth():
    truth, noisy = true_and_noisy_boxes()
    shapes = shapes_for(truth, noisy)
    err0, iou0 = box_errors(noisy, truth)
    # semi-automatic: the true box of frame 0 is given. Paper settings (crop grown in height
    # only): the boxes cut the shapes, ICP is pulled towards them, a modest gain
    res = optimize_track_coherence(noisy, shapes, base_row=0, base_box=truth[0])
    err1, iou1 = box_errors(res.boxes, truth)
    assert res.used.all() and res.reference_row == 0 and res.accepted.sum() >= 20
    assert err1 < 0.8 * err0 and iou1 > iou0
    np.testing.assert_allclose(res.boxes[0], truth[0])
    # with 1 m more length and width in the crop the whole shape is registered
    wide = TCOSettings(xy_margin=1.0)
    res = optimize_track_coherence(noisy, shapes, base_row=0, base_box=truth[0], settings=wide)
    err2, iou2 = box_errors(res.boxes, truth)
    assert err2 < 0.35 * err0 and iou2 > 0.9 > iou0
    # automatic: a coherent track (shapes agree) with the sizes of the densest frame
    auto = optimize_track_coherence(noisy, shapes, settings=wide)
    err3, _ = box_errors(auto.boxes, truth)
    assert err3 < err0 and np.ptp(auto.boxes[:, 3:6], axis=0).max() == 0.0


def test_few_usable_frames_and_bad_input():
    truth, noisy = true_and_noisy_boxes(5)
    few = [np.zeros((0, 3))] * 4 + [to_box_frame(place(car_shape(), truth[4]), noisy[4])]
    res = optimize_track_coherence(noisy, few)
    np.testing.assert_array_equal(res.boxes, noisy)          # unchanged
    assert res.reference_row == -1 and not res.accepted.any()
    empty = optimize_track_coherence(np.zeros((0, 7)), [])
    assert empty.boxes.shape == (0, 7)
    with pytest.raises(ValueError, match='NaN'):
        optimize_track_coherence(np.full((1, 7), np.nan), [np.zeros((0, 3))])
    with pytest.raises(ValueError, match='shapes for'):
        optimize_track_coherence(noisy, few[:2])
    with pytest.raises(ValueError, match='base_row'):
        optimize_track_coherence(noisy, few, base_box=truth[0])
    with pytest.raises(ValueError, match='TCOSettings'):
        TCOSettings(k=0)


def write_track_sequence(tmp_path, n=20):
    """A sequence of one car (rigid shape) + ground, a noisy track of it and a pedestrian."""
    truth, noisy = true_and_noisy_boxes(n)
    rng = np.random.default_rng(5)
    frames = []
    for i in range(n):
        pose = yaw_pose(1.0 * i, 0.0, 0.0, 0.02 * i)
        car = place(car_shape(seed=i), truth[i])
        ground = np.c_[rng.uniform(-30, 60, (300, 2)), np.full(300, -0.05)]
        world = np.vstack([car, ground])
        ego = (world - pose[:3, 3]) @ pose[:3, :3]
        pts = np.c_[ego, np.zeros(len(ego))].astype(np.float32)
        gt = GTInstances(world_to_ego_boxes(truth[i:i + 1], pose), [0], ['car'], [len(car)])
        frames.append(FrameData(0.1 * i, pose, pts, gt, i))
    seq = write_sequence(tmp_path / 'seqs', 'tco', frames, {})
    ped = Track('ped', 1, np.arange(n), noisy + [0, 8, 0, 0, 0, 0, 0], np.full(n, 0.5))
    ts = TrackSet('tco', [Track('car', 0, np.arange(n), noisy, np.full(n, 0.9)), ped], n)
    return seq, ts, truth, noisy


def test_registered_optimizer_on_a_written_sequence(tmp_path):
    seq, ts, truth, noisy = write_track_sequence(tmp_path)
    tco = TASK_UTILS.build(dict(type='TrackCoherenceOptimizer', classes=['Car', 'Cyclist'],
                                xy_margin=1.0))
    bases = gt_base_boxes(ts, seq)
    assert set(bases) == {'car'} and bases['car'].gt_track_id == 'car'
    np.testing.assert_allclose(bases['car'].box, truth[bases['car'].row], atol=1e-9)
    out = tco.run(ts, seq, base_boxes=bases)
    car = next(t for t in out.trackset if t.track_id == 'car')
    err0, iou0 = box_errors(noisy, truth)
    err1, iou1 = box_errors(car.boxes_world, truth)
    assert err1 < 0.5 * err0 and iou1 > iou0 + 0.1
    ped = next(t for t in out.trackset if t.track_id == 'ped')
    np.testing.assert_array_equal(ped.boxes_world, ts.tracks[1].boxes_world)  # not rigid
    assert set(out.results) == {'car'} and out.trackset.metainfo['tco']['k'] == 10
    # plain call, no registry, automatic mode
    auto = TrackCoherenceOptimizer()(ts, seq)
    assert len(auto) == 2
    with pytest.raises(ValueError, match='not in class_names'):
        TrackCoherenceOptimizer(classes=['Truck'])


def test_shape_picture_before_after_and_gt(tmp_path):
    """tools/analysis_tools/plot_tco_shapes.py draws the stacked shapes of a track before / after
    TCO and by
    its GT boxes; the TCO boxes stack the rigid shape tighter than the noisy ones."""

    from ctrl_plugin.postprocess import crop_track_points
    from ctrl_plugin.visualization.shapes import stack_shapes
    seq, ts, truth, noisy = write_track_sequence(tmp_path)
    tco = TrackCoherenceOptimizer(xy_margin=1.0)
    out = tco.run(ts, seq, base_boxes=gt_base_boxes(ts, seq)).trackset
    for name, t in (('before', ts), ('after', out)):
        (tmp_path / name).mkdir()
        t.save(tmp_path / name / 'tco.npz')

    dense = car_shape(n=20000, seed=99)

    def spread(trackset):   # mean distance of the stacked shape to the true surface
        from scipy.spatial import cKDTree
        crops = crop_track_points(TrackSet('tco', trackset.tracks[:1], 20), seq)['car']
        pts = stack_shapes(crops.points)
        pts = pts[pts[:, 2] > -0.78]          # not the ground under the car
        return float(cKDTree(dense).query(pts)[0].mean())
    assert spread(out) < 0.6 * spread(ts)
    tool = load_tool('plot_tco_shapes')
    png = tmp_path / 'shapes.png'
    assert tool.main(['--seq-root', str(tmp_path / 'seqs'), '--sequence', 'tco', '--before',
                      str(tmp_path / 'before'), '--after', str(tmp_path / 'after'), '--out',
                      str(png), '--tracks', '1']) == 0
    assert png.stat().st_size > 10000


def test_paper_preset_is_the_papers_procedure_and_accepts_inf():
    from ctrl_plugin.postprocess.tco import TCO_PRESETS
    paper = TCOSettings.preset('paper')
    assert math.isinf(paper.max_translation) and math.isinf(paper.max_rotation)
    assert paper.anchor == 'base' and paper.icp == 'point_to_point'
    assert paper.voxel_size == 0 and paper.max_shape_points == 0 and not paper.reference_gate
    assert (paper.k, paper.min_points, paper.max_correspondence) == (10, 60, 2.0)
    assert TCOSettings.preset('ours') == TCOSettings()
    assert TCOSettings.preset('sparse', k=4).k == 4 and set(TCO_PRESETS) == {
        'paper', 'ours', 'sparse'}
    assert paper.to_json()['max_translation'] == 'inf'
    with pytest.raises(ValueError, match='nan'):
        TCOSettings(max_translation=float('nan'))
    with pytest.raises(ValueError, match='voxel_size'):
        TCOSettings(voxel_size=math.inf)
    with pytest.raises(ValueError, match='preset'):
        TCOSettings.preset('papr')
    with pytest.raises(TypeError, match='kk'):
        TCOSettings.preset('paper', kk=3)
    # the paper's procedure runs end to end: with no trust region every gated pose is kept
    truth, noisy = true_and_noisy_boxes(30)
    shapes = [to_box_frame(place(car_shape(seed=i), truth[i]), noisy[i]) for i in range(30)]
    res = optimize_track_coherence(noisy, shapes, base_row=0, base_box=truth[0],
                                   settings=paper)
    assert res.used.all() and np.isfinite(res.boxes).all()


def test_optimizer_built_from_a_preset_through_the_registry():
    step = TASK_UTILS.build(dict(type='TrackCoherenceOptimizer', preset='paper', k=5))
    assert step.settings == TCOSettings.preset('paper', k=5)
    with pytest.raises(TypeError, match='icp_mode'):
        TASK_UTILS.build(dict(type='TrackCoherenceOptimizer', icp_mode='x'))
