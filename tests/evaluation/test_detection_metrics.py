import math

import numpy as np
import pytest

from ctrl_plugin.evaluation.functional import (
    EvalSet,
    average_precision,
    evaluate_detection,
    match_all_cutoffs,
)


def make_set(frame, boxes, labels, scores=None, num_points=None, difficulty=None,
             n_frames=None):
    frame = np.asarray(frame, np.int64)
    k = len(frame)
    n_frames = n_frames or (int(frame.max()) + 1 if k else 1)
    return EvalSet(frame, np.asarray(boxes, float).reshape(-1, 7), np.asarray(labels, np.int64),
                   np.ones(k) if scores is None else np.asarray(scores, float),
                   np.arange(k), np.full(k, 50) if num_points is None else np.asarray(num_points),
                   np.ones(k, np.int64) if difficulty is None else np.asarray(difficulty),
                   np.zeros(k, np.int64), {f: ('s', f) for f in range(n_frames)})


def scene(n=40, seed=0):
    rng = np.random.default_rng(seed)
    frames = rng.integers(0, 8, n)
    boxes = np.c_[rng.uniform(-40, 40, (n, 2)), np.zeros(n), np.full(n, 4.5), np.full(n, 1.9),
                  np.full(n, 1.6), rng.uniform(-math.pi, math.pi, n)]
    # keep boxes apart so that GT do not overlap each other
    boxes[:, 0] = np.arange(n) * 6.0 - 120
    return frames, boxes


def test_perfect_predictions():
    f, b = scene()
    gt = make_set(f, b, np.zeros(len(f)))
    pred = make_set(f, b, np.zeros(len(f)), scores=np.linspace(0.3, 0.9, len(f)))
    res = evaluate_detection(gt, pred)
    for level in (1, 2):
        assert res.ap[('Car', level)] == pytest.approx(1.0)
        assert res.aph[('Car', level)] == pytest.approx(1.0)
    assert math.isnan(res.ap[('Pedestrian', 2)])


def test_near_heading_flip_gives_ap_one_aph_near_zero():
    f, b = scene()
    gt = make_set(f, b, np.zeros(len(f)))
    flipped = b.copy()
    flipped[:, 6] += math.pi - 1e-3
    res = evaluate_detection(gt, make_set(f, flipped, np.zeros(len(f)), scores=np.full(len(f), .8)))
    assert res.ap[('Car', 2)] == pytest.approx(1.0, abs=1e-6)
    assert res.aph[('Car', 2)] == pytest.approx(1e-3 / math.pi, abs=1e-6)


def test_exact_heading_flip_is_a_tp_with_heading_weight_zero():
    # the official op, run on boxes turned by exactly π, counts them as TPs with heading
    # accuracy 0: AP 1, APH 0 (the recall-0 point takes the next point's precision, 0)
    b = np.array([[0, 0, 0, 4.5, 1.9, 1.6, 0.0], [10, 0, 0, 4.5, 1.9, 1.6, 0.0]])
    flipped = b.copy()
    flipped[:, 6] = math.pi
    res = evaluate_detection(make_set([0, 0], b, [0, 0]),
                             make_set([0, 0], flipped, [0, 0], scores=[0.5, 0.5]))
    c = res.curves[('Car', 2)]
    assert (c.tp[0], c.fp[0], c.fn[0], c.matched[0], c.tp_heading[0]) == (2, 0, 0, 2, 0.0)
    assert res.ap[('Car', 2)] == pytest.approx(1.0) and res.aph[('Car', 2)] == 0.0


def test_exact_flip_aph_golden_mixed_scores():
    # four exact boxes; the 2nd and 4th by score turned by exactly π (TP, weight 0).
    # (recall, heading precision): (1, 2/4), (.75, 2/3), (.5, 1/2), (.25, 1), (0, 1).
    # Envelope: .5 on [.8, 1], 2/3 on [.3, .75], 1 on [0, .25], linear inside the 0.05 steps
    # → APH = .25 + (1 + 2/3)/2·.05 + 2/3·.45 + (2/3 + 1/2)/2·.05 + .5·.2 = 173/240.
    # (Flips skipped as neither TP nor FP would give 1.0.)
    b = np.array([[x * 10.0, 0, 0, 4.5, 1.9, 1.6, 0.2] for x in range(4)])
    pred = b.copy()
    pred[[1, 3], 6] += math.pi
    res = evaluate_detection(make_set([0] * 4, b, [0] * 4),
                             make_set([0] * 4, pred, [0] * 4, scores=[0.9, 0.8, 0.7, 0.6]))
    assert res.ap[('Car', 2)] == pytest.approx(1.0)
    assert res.aph[('Car', 2)] == pytest.approx(173 / 240, abs=1e-9)


def test_aph_golden_square_boxes_quarter_turn():
    # square boxes turned by π/2: IoU 1, heading accuracy 0.5. The official APH weights only
    # the precision: points (recall 1, precision 0.5) and (0, 1) → APH 0.5 (a heading-
    # weighted recall would give (0.5, 0.5) → 0.25)
    b = np.array([[x * 10.0, 0, 0, 2.0, 2.0, 1.6, 0.3] for x in range(5)])
    turned = b.copy()
    turned[:, 6] += math.pi / 2
    gt, pred = make_set([0] * 5, b, [0] * 5), make_set([0] * 5, turned, [0] * 5,
                                                       scores=[0.6] * 5)
    res = evaluate_detection(gt, pred)
    assert res.ap[('Car', 2)] == pytest.approx(1.0)
    assert res.aph[('Car', 2)] == pytest.approx(0.5, abs=1e-9)


def test_class_with_gt_and_no_predictions_is_zero_and_counts_in_mean():
    f, b = scene(n=20)
    labels = np.r_[np.zeros(10), np.ones(10)]  # 10 Car, 10 Pedestrian GT
    gt = make_set(f, b, labels)
    pred = make_set(f[:10], b[:10], np.zeros(10), scores=np.full(10, 0.7))  # Car only
    res = evaluate_detection(gt, pred)
    assert res.ap[('Car', 2)] == pytest.approx(1.0)
    assert res.ap[('Pedestrian', 2)] == 0.0 and res.aph[('Pedestrian', 2)] == 0.0
    assert math.isnan(res.ap[('Cyclist', 2)])  # no GT: NaN and out of the mean
    assert res.mean('aph', 2) == pytest.approx(0.5)
    assert res.mean('ap', 1) == pytest.approx(0.5)


def test_iou_just_below_threshold_gives_zero():
    f, b = scene()
    shifted = b.copy()
    # shift along the heading: IoU = (l - d) / (l + d); just below 0.7 for d slightly > l*0.3/1.7
    d = 4.5 * 0.3 / 1.7 + 0.02
    shifted[:, 0] += d * np.cos(b[:, 6])
    shifted[:, 1] += d * np.sin(b[:, 6])
    res = evaluate_detection(make_set(f, b, np.zeros(len(f))),
                             make_set(f, shifted, np.zeros(len(f)), scores=np.full(len(f), .9)))
    assert res.ap[('Car', 2)] == 0.0
    shifted_ok = b.copy()
    d = 4.5 * 0.3 / 1.7 - 0.02
    shifted_ok[:, 0] += d * np.cos(b[:, 6])
    shifted_ok[:, 1] += d * np.sin(b[:, 6])
    res = evaluate_detection(make_set(f, b, np.zeros(len(f))),
                             make_set(f, shifted_ok, np.zeros(len(f)), scores=np.full(len(f), .9)))
    assert res.ap[('Car', 2)] == pytest.approx(1.0)


def test_sixty_percent_subset():
    f, b = scene(n=50)
    rng = np.random.default_rng(1)
    keep = rng.permutation(50)[:30]
    res = evaluate_detection(make_set(f, b, np.zeros(50)),
                             make_set(f[keep], b[keep], np.zeros(30),
                                      scores=rng.uniform(0.2, 0.9, 30)))
    assert res.ap[('Car', 1)] == pytest.approx(0.6)
    assert res.ap[('Car', 2)] == pytest.approx(0.6)


def test_level_rules_and_zero_point_gt():
    # 4 GT in one frame: 2 LEVEL_1, 1 LEVEL_2 (3 points), 1 with 0 points (dropped)
    b = np.array([[x * 10.0, 0, 0, 4.5, 1.9, 1.6, 0] for x in range(4)])
    gt = make_set([0] * 4, b, [0] * 4, num_points=[50, 50, 3, 0], difficulty=[1, 1, 2, 2])
    # predictions: on L1 GT #0, on L2 GT #2, on the 0-point GT #3
    pred = make_set([0] * 3, b[[0, 2, 3]], [0] * 3, scores=[0.9, 0.8, 0.7])
    res = evaluate_detection(gt, pred)
    assert res.num_gt[('Car', 1)] == 2 and res.num_gt[('Car', 2)] == 3
    c1, c2 = res.curves[('Car', 1)], res.curves[('Car', 2)]
    # at cutoff 0: TP 2 (incl. the L2 match), FP 1 (the 0-point GT is not there)
    assert (c2.tp[0], c2.fp[0], c2.fn[0]) == (2, 1, 1)
    assert (c1.tp[0], c1.fp[0], c1.fn[0]) == (2, 1, 1)  # only L1 GT #1 is missed at L1


def test_no_predictions_and_no_gt():
    f, b = scene()
    gt = make_set(f, b, np.zeros(len(f)))
    empty = make_set([], np.zeros((0, 7)), [], n_frames=8)
    res = evaluate_detection(gt, empty)
    assert res.ap[('Car', 2)] == 0.0 and res.aph[('Car', 1)] == 0.0
    res = evaluate_detection(empty, make_set(f, b, np.zeros(len(f))))
    assert math.isnan(res.ap[('Car', 2)])


def test_average_precision_envelope_golden():
    # points: (r=0.5, p=1.0), (r=1.0, p=0.5) → envelope with 0.05 steps inside the gap
    ap = average_precision(np.array([0.5, 1.0]), np.array([1.0, 0.5]))
    # trapezoids: [0, 0.5] at 1, then 0.5 → 0.95 at 0.5 except the first step 0.5→0.55
    expected = 0.5 * 1.0 + 0.05 * (1.0 + 0.5) / 2 + 0.45 * 0.5
    assert ap == pytest.approx(expected)


def test_matching_prefers_higher_total_iou_and_respects_cutoffs():
    iou = np.array([[0.9, 0.8], [0.85, 0.0]])
    scores = np.array([0.9, 0.5])
    cutoffs = np.array([0.0, 0.6])
    m = match_all_cutoffs(iou, scores, cutoffs, 0.7)
    pairs = {(int(p), int(g), int(lo), int(hi)) for p, g, lo, hi in
             zip(m.pred, m.gt, m.cut_lo, m.cut_hi)}
    # both predictions in (cutoff 0): the optimum is p0-g1 + p1-g0; only p0 in: p0-g0
    assert pairs == {(0, 1, 0, 1), (1, 0, 0, 1), (0, 0, 1, 2)}


def test_predictions_on_unannotated_frames_are_not_false_positives(tmp_path):
    """Frame 1 has no GT annotation (gt None): its predictions are left out with a warning,
    not counted as false positives (frame 0's one correct box keeps AP = 1)."""
    from ctrl_plugin.evaluation.functional import detections_eval_set, gt_eval_set
    from ctrl_plugin.geometry import yaw_pose
    from ctrl_plugin.sequences import FrameData, write_sequence
    from ctrl_plugin.structures import FrameDetections, GTInstances, SequenceDetections
    box = np.array([[5.0, 0, 0, 4.5, 1.9, 1.6, 0]])
    frames = [FrameData(0.0, yaw_pose(), np.zeros((4, 4), np.float32),
                        GTInstances(box, [0], ['a'], [50]), 0),
              FrameData(0.1, yaw_pose(), np.zeros((4, 4), np.float32), None, 1)]
    seq = write_sequence(tmp_path, 's', frames, {})
    dets = SequenceDetections('s', [FrameDetections(box, [0.9], [0]),
                                    FrameDetections(np.repeat(box, 10, 0), [0.9] * 10,
                                                    [0] * 10)])
    with pytest.warns(UserWarning, match='1 frame.*no GT annotation'):
        pred = detections_eval_set([seq], [dets])
    assert len(pred) == 1
    assert evaluate_detection(gt_eval_set([seq]), pred).ap[('Car', 2)] == pytest.approx(1.0)
