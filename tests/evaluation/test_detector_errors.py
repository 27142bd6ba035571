"""Error statistics of a detector (the realism benchmark's definitions) on constructed cases."""
import math

import numpy as np
import pytest

from ctrl_plugin.evaluation.functional.detector_errors import (
    box_errors,
    component_stats,
    detector_error_stats,
    greedy_centre_match,
)

CLASSES = ('Car', 'Pedestrian', 'Cyclist')


def _tracks(values_per_track):
    track = np.concatenate([[f't{k}'] * len(v) for k, v in enumerate(values_per_track)])
    frame = np.concatenate([np.arange(len(v)) for v in values_per_track])
    return track, frame, np.concatenate(values_per_track)


def test_white_noise_rho1_zero_ma5_one_over_root_five():
    rng = np.random.default_rng(0)
    st = component_stats(*_tracks([rng.normal(0, 0.1, 2000) for _ in range(20)]))
    assert abs(st.rho1) < 0.03
    assert st.ma5 == pytest.approx(1 / math.sqrt(5), abs=0.02)
    assert st.bias < 0.01
    assert st.rms == pytest.approx(0.1, rel=0.02)


def test_constant_per_track_offset_bias_one_ma5_one():
    rng = np.random.default_rng(1)
    st = component_stats(*_tracks([np.full(50, rng.normal(0, 0.2)) for _ in range(30)]))
    assert st.bias == pytest.approx(1.0)
    assert st.ma5 == pytest.approx(1.0)
    assert math.isnan(st.rho1)  # no within-track deviation at all


def test_ar1_rho1_recovers_its_coefficient():
    rng = np.random.default_rng(2)
    tracks = []
    for _ in range(20):
        e = np.zeros(1000)
        for i in range(1, 1000):
            e[i] = 0.7 * e[i - 1] + rng.normal(0, 0.1)
        tracks.append(e)
    assert component_stats(*_tracks(tracks)).rho1 == pytest.approx(0.7, abs=0.03)


def test_gaps_are_not_consecutive_and_shrink_the_window():
    # frames 0, 1, 5, 6: only (0,1) and (5,6) are consecutive; the smoother at frame 0 sees
    # frames 0 and 1 only (golden by hand)
    track = np.array(['a'] * 4)
    frame = np.array([0, 1, 5, 6])
    values = np.array([1.0, 3.0, -1.0, -3.0])
    st = component_stats(track, frame, values)
    # smoothed: [2, 2, -2, -2] → ma5 = sqrt(4 / 5)
    assert st.ma5 == pytest.approx(math.sqrt(4 / 5))
    # deviations from the track mean (0): pairs (1, 3) and (-1, -3) → perfectly correlated
    assert st.rho1 == pytest.approx(1.0)


def test_box_errors_in_the_gt_frame_and_flip():
    gt = np.array([[0, 0, 0, 4, 2, 1.5, math.pi / 2]])
    det = np.array([[0.0, 0.5, 0.1, 4.4, 2.0, 1.5, math.pi / 2 + math.pi + 0.05]])
    err, flipped, bev = box_errors(det, gt)
    # a 0.5 m offset along +y is +0.5 along a heading of +90°
    np.testing.assert_allclose(err[0, :2], [0.5, 0.0], atol=1e-12)
    assert err[0, 2] == pytest.approx(0.1)
    assert err[0, 3] == pytest.approx(0.1)
    assert err[0, 6] == pytest.approx(0.05)
    assert flipped[0] and bev[0] == pytest.approx(0.5)
    # an exact π flip: flipped, residual 0
    det[0, 6] = math.pi / 2 - math.pi
    err, flipped, _ = box_errors(det, gt)
    assert flipped[0] and err[0, 6] == pytest.approx(0.0, abs=1e-12)


def test_greedy_match_by_ascending_distance_with_gate():
    det = np.array([[0.0, 0.0], [0.9, 0.0], [5.0, 0.0]])
    gt = np.array([[1.0, 0.0], [-0.5, 0.0]])
    # closest pair first: det1-gt0 (0.1), then det0-gt1 (0.5); det2 beyond the gate
    np.testing.assert_array_equal(greedy_centre_match(det, gt, 2.0), [1, 0, -1])
    np.testing.assert_array_equal(greedy_centre_match(det, gt, 0.3), [-1, 0, -1])
    assert greedy_centre_match(det[:0], gt, 2.0).shape == (0,)
    np.testing.assert_array_equal(greedy_centre_match(det, gt[:0], 2.0), [-1, -1, -1])


def test_class_stats_scores_fp_share_and_short_tracks():
    rng = np.random.default_rng(3)
    frames = []
    for i in range(40):
        gt = np.array([[10.0 + i, 0, 0, 4.5, 1.9, 1.6, 0.0], [0, 10.0, 0, 0.8, 0.8, 1.7, 0.0]])
        err = rng.normal(0, 0.2)
        det = np.array([[10.0 + i + err, 0, 0, 4.5, 1.9, 1.6, 0.0],
                        [30.0, 30.0, 0, 4.5, 1.9, 1.6, 0.0]])  # an FP far from any GT
        score = np.array([1.0 - abs(err), 0.2 if i % 2 else 0.95])
        frames.append(dict(sequence='s', frame=i, gt_boxes=gt, gt_labels=np.array([0, 1]),
                           gt_ids=np.array(['car', 'ped']), det_boxes=det, det_scores=score,
                           det_labels=np.array([0, 0])))
    stats = detector_error_stats(frames, CLASSES)
    car = stats['Car']
    assert car.tracks == 1 and car.boxes == 40 and car.matched == 40 and car.unmatched == 40
    assert car.fp_share == pytest.approx(0.5)
    assert car.score_accuracy == pytest.approx(1.0)  # the score is a function of the error
    # matched scores ≥ 0.8 mostly; half of the FPs score 0.95
    assert 0.4 < car.auc < 0.7
    assert car.flip_rate == 0.0
    assert stats['Pedestrian'].matched == 0 and math.isnan(stats['Pedestrian'].flip_rate)
    assert stats['Pedestrian'].tracks == 0
    assert math.isnan(stats['Pedestrian'].components['long'].rms)
