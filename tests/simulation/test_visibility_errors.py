"""The simulated detector v3: box errors from what the sensor sees."""
import dataclasses
import math

import numpy as np
import pytest

from ctrl_plugin.geometry import yaw_pose
from ctrl_plugin.sequences import FrameData, write_sequence
from ctrl_plugin.simulation import DEFAULT_PRESET, DETECTOR_PRESETS, SimulatedDetector
from ctrl_plugin.simulation.visibility_errors import (
    VisibilityErrorModel,
    box_visibility,
    latent_quality,
    new_track_state,
    perturb_box,
)
from ctrl_plugin.structures import GTInstances

QUIET = VisibilityErrorModel(pull=(0.0, 0.0), extent_gain=(0.0, 0.0), bias_centre=(0.0, 0.0),
                             drift_centre=(0.0, 0.0), white_centre=(0.0, 0.0), bias_z=0.0,
                             drift_z=0.0, white_z=0.0, bias_size=(0.0, 0.0, 0.0),
                             drift_size=0.0, white_size=0.0, bias_yaw=0.0, drift_yaw=0.0,
                             white_yaw=0.0, flip_prob=0.0)


def test_v3_is_the_default_preset_and_v2_is_kept():
    assert DEFAULT_PRESET == 'waymo_offline_v3'
    assert DETECTOR_PRESETS['waymo_offline_v3'].visibility is not None
    assert DETECTOR_PRESETS['waymo_offline_v2'].visibility is None
    assert DETECTOR_PRESETS['waymo_offline'].visibility is None


def test_box_visibility_of_a_rear_face():
    # a car at the origin heading +x; points on its rear face only (x = -2.2)
    box = np.array([0.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.0])
    pts = np.array([[-2.2, y, z] for y in (-0.9, 0.0, 0.9) for z in (0.5, 1.0)])
    vis = box_visibility(pts, box)
    np.testing.assert_allclose(vis.centroid, [-2.2, 0.0])
    np.testing.assert_allclose(vis.extent, [0.0, 1.8 / 1.9])
    assert vis.count == 6
    # the same in a box turned by 90°: box-frame values unchanged
    turned = box.copy()
    turned[6] = math.pi / 2
    rot = np.c_[-pts[:, 1], pts[:, 0], pts[:, 2]]
    np.testing.assert_allclose(box_visibility(rot, turned).centroid, [-2.2, 0.0], atol=1e-12)
    # ground returns (below 0.2 m) are ignored; fewer than 2 points: None
    assert box_visibility(np.array([[0.0, 0.0, 0.1], [1.0, 0.0, 0.1]]), box) is None


def test_quiet_model_returns_the_gt_box_and_pull_moves_towards_the_points():
    rng = np.random.default_rng(0)
    box = np.array([5.0, 2.0, -1.0, 4.5, 1.9, 1.6, 0.3])
    st = new_track_state(QUIET, rng)
    np.testing.assert_allclose(perturb_box(box, 100, None, st, QUIET, rng), box)
    pulled = dataclasses.replace(QUIET, pull=(0.1, 0.0))
    vis = box_visibility(np.array([[-2.2, 0.0, 0.5], [-2.2, 0.5, 1.0]]) @ np.array(
        [[math.cos(0.3), math.sin(0.3), 0], [-math.sin(0.3), math.cos(0.3), 0], [0, 0, 1]])
        + [5.0, 2.0, -1.0], box)
    out = perturb_box(box, 100, vis, new_track_state(pulled, rng), pulled, rng)
    # 0.1 × the centroid's −2.2 m along the heading: 0.22 m back
    along = (out[0] - box[0]) * math.cos(0.3) + (out[1] - box[1]) * math.sin(0.3)
    assert along == pytest.approx(-0.22)
    # the extent term shortens a box seen end-on
    short = dataclasses.replace(QUIET, extent_gain=(0.1, 0.0), extent_ref=0.7)
    out = perturb_box(box, 100, vis, new_track_state(short, rng), short, rng)
    assert out[3] == pytest.approx(4.5 * (1 + 0.1 * (0.0 - 0.7)))


def test_latent_quality_mixes_accuracy_and_the_track_latent():
    st = new_track_state(QUIET, np.random.default_rng(1))
    m = dataclasses.replace(QUIET, score_weight=1.0, score_scale=0.25)
    assert latent_quality(0.0, st, m) == pytest.approx(1.0)
    assert latent_quality(0.25, st, m) == pytest.approx(math.exp(-1))
    m0 = dataclasses.replace(QUIET, score_weight=0.0)
    assert latent_quality(0.0, st, m0) == latent_quality(1.0, st, m0) == pytest.approx(
        st.quality)


def seen_from_behind(tmp_path, n_frames=30):
    """One car 10 m ahead heading away from the sensor: only its rear face has points."""
    frames = []
    for i in range(n_frames):
        box = np.array([[10.0, 0.0, 0.0, 4.5, 1.9, 1.6, 0.0]])
        pts = np.array([[7.8, y, z, 0.5, 0] for y in np.linspace(-0.9, 0.9, 10)
                        for z in (0.4, 0.8, 1.2)], np.float32)
        gt = GTInstances(box, [0], ['car'], [len(pts)])
        frames.append(FrameData(0.1 * i, yaw_pose(), pts, gt, i))
    return write_sequence(tmp_path, 'rear', frames, {})


def test_v3_detector_pulls_a_car_seen_from_behind_towards_the_sensor(tmp_path):
    seq = seen_from_behind(tmp_path)
    cfg = dataclasses.replace(DETECTOR_PRESETS['waymo_offline_v3'], fp_per_frame=0.0,
                              duplicate_prob=0.0, persistent=None)
    a = SimulatedDetector(config=cfg, seed=2).detect_sequence(seq)
    b = SimulatedDetector(config=cfg, seed=2).detect_sequence(seq)
    for fa, fb in zip(a.frames, b.frames):
        np.testing.assert_array_equal(fa.bboxes_3d, fb.bboxes_3d)
    # the same random streams without the visibility terms
    blind = dataclasses.replace(cfg, visibility={
        k: dataclasses.replace(m, pull=(0.0, 0.0), extent_gain=(0.0, 0.0))
        for k, m in cfg.visibility.items()})
    c = SimulatedDetector(config=blind, seed=2).detect_sequence(seq)
    seen = [(fa.bboxes_3d[0], fc.bboxes_3d[0]) for fa, fc in zip(a.frames, c.frames) if len(fa)]
    assert len(seen) > 20
    m = cfg.visibility[0]
    for with_vis, without in seen:
        # the centroid of the rear face is 2.2 m behind the centre: pulled 2.2 × pull nearer
        assert with_vis[0] - without[0] == pytest.approx(-2.2 * m.pull[0], abs=1e-6)
        # extent 0 along the length: shorter by 4.5 m × extent_gain × extent_ref
        assert with_vis[3] - without[3] == pytest.approx(
            4.5 * m.extent_gain[0] * (0.0 - m.extent_ref), abs=1e-5)
