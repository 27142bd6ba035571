import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from ctrl_plugin.evaluation.functional import (
    EvalSet,
    evaluate_all,
    evaluate_detection,
    evaluate_inspection,
    evaluate_mot,
    export_npz,
    load_npz,
)
from ctrl_plugin.geometry import iou_3d


def tracks_set(frames, xs, ids, scores=None, n_frames=None, label=0):
    k = len(frames)
    boxes = np.c_[np.asarray(xs, float), np.zeros((k, 2)), np.full(k, 4.0), np.full(k, 2.0),
                  np.full(k, 1.5), np.zeros(k)]
    n_frames = n_frames or max(frames) + 1
    return EvalSet(np.asarray(frames, np.int64), boxes, np.full(k, label, np.int64),
                   np.ones(k) if scores is None else np.asarray(scores, float),
                   np.asarray(ids, np.int64), np.full(k, 40), np.ones(k, np.int64),
                   np.zeros(k, np.int64), {f: ('seq', f) for f in range(n_frames)})


def two_objects(n=10):
    # GT: object 0 at x = 0, object 1 at x = 20, frames 0..n-1
    frames = [f for f in range(n) for _ in range(2)]
    return tracks_set(frames, [0.0, 20.0] * n, [0, 1] * n)


def test_perfect_tracks():
    gt = two_objects()
    res = evaluate_mot(gt, two_objects())['Car']
    assert res.mota == pytest.approx(1.0) and res.mismatches == 0
    assert res.motp == pytest.approx(0.0, abs=1e-5)


def test_known_switches_and_misses():
    n = 10
    gt = two_objects(n)
    frames, xs, ids = [], [], []
    for f in range(n):
        # track ids swap at frame 5 (2 switches); object 1 missed in frames 8, 9
        a, b = (100, 200) if f < 5 else (200, 100)
        frames += [f]
        xs += [0.0]
        ids += [a]
        if f < 8:
            frames += [f]
            xs += [20.0]
            ids += [b]
    pred = tracks_set(frames, xs, ids, n_frames=n)
    res = evaluate_mot(gt, pred)['Car']
    assert res.mismatches == 2
    assert res.mota == pytest.approx(1 - (2 + 0 + 2) / 20)


def test_mota_and_ids_match_motmetrics():
    mm = pytest.importorskip('motmetrics')
    rng = np.random.default_rng(0)
    n, objs = 30, 5
    frames, xs, ids = [], [], []
    pf, px, pid, ps = [], [], [], []
    for f in range(n):
        for o in range(objs):
            frames.append(f)
            xs.append(o * 10.0 + 0.05 * f)
            ids.append(o)
            if rng.random() < 0.85:  # detected, with noise and occasional id change
                pf.append(f)
                px.append(o * 10.0 + 0.05 * f + rng.normal(0, 0.3))
                pid.append(o + 100 * (f // 12) * (o % 2))
                ps.append(1.0)
        if rng.random() < 0.3:  # a false positive
            pf.append(f)
            px.append(75.0 + rng.normal())
            pid.append(999)
            ps.append(1.0)
    gt = tracks_set(frames, xs, ids, n_frames=n)
    pred = tracks_set(pf, px, pid, ps, n_frames=n)
    ours = evaluate_mot(gt, pred, cutoffs=np.array([0.0]), rules='motmetrics')['Car']
    acc = mm.MOTAccumulator(auto_id=False)
    for f in range(n):
        g, p = gt.frame_id == f, pred.frame_id == f
        iou = iou_3d(gt.boxes[g], pred.boxes[p]).astype(float)
        dist = np.where(iou >= 0.7, 1.0 - iou, np.nan)
        acc.update(gt.track_ids[g].tolist(), pred.track_ids[p].tolist(), dist, frameid=f)
    summary = mm.metrics.create().compute(acc, metrics=['mota', 'num_switches'])
    assert ours.mismatches == int(summary['num_switches'].iloc[0])
    assert ours.mota == pytest.approx(float(summary['mota'].iloc[0]), abs=1e-9)


def eviction_case(n_frames):
    # t0: o1-h1, o2-h2; t1: only o1, matched by h2 (h1 gone, o2 absent);
    # t2: o1-h2 again, o2 back and matched by a new track h3
    frames = [0, 0, 1, 2, 2][:{2: 3, 3: 5}[n_frames]]
    gt = tracks_set(frames, [0.0, 20.0, 0.0, 0.0, 20.0][:len(frames)],
                    [1, 2, 1, 1, 2][:len(frames)], n_frames=n_frames)
    pred = tracks_set(frames, [0.0, 20.0, 0.0, 0.0, 20.0][:len(frames)],
                      [11, 12, 12, 12, 13][:len(frames)], n_frames=n_frames)
    return gt, pred


def test_mismatch_by_eviction_golden():
    gt, pred = eviction_case(2)
    # official: o1 changes track (+1) and h2 leaves o2, which is absent (+1)
    res = evaluate_mot(gt, pred)['Car']
    assert res.mismatches == 2 and res.mota == pytest.approx(1 - 2 / 3)
    assert evaluate_mot(gt, pred, rules='motmetrics')['Car'].mismatches == 1


def test_reacquisition_after_eviction_is_not_a_switch():
    gt, pred = eviction_case(3)
    # o2 was evicted at t1, so h3 taking it at t2 is no switch (official); motmetrics still
    # remembers o2 → h2 and counts one
    res = evaluate_mot(gt, pred)['Car']
    assert res.mismatches == 2 and res.mota == pytest.approx(1 - 2 / 5)
    assert evaluate_mot(gt, pred, rules='motmetrics')['Car'].mismatches == 2
    assert res.motp == pytest.approx(0.0, abs=1e-6)


def test_no_positive_mota_reports_zeros():
    # one GT per frame, never matched; two far false positives per frame with score 0.5:
    # MOTA < 0 up to cutoff 0.5, exactly 0 above → official: every number 0
    gt = tracks_set(list(range(5)), [0.0] * 5, [1] * 5)
    pred = tracks_set([f for f in range(5) for _ in range(2)], [50.0, 80.0] * 5,
                      [7, 8] * 5, scores=[0.5] * 10)
    res = evaluate_mot(gt, pred)['Car']
    assert (res.mota, res.motp, res.miss_ratio, res.mismatch_ratio, res.fp_ratio) == (0,) * 5
    assert (res.mismatches, res.matches, res.cutoff) == (0, 0, 0.0)
    mm_rules = evaluate_mot(gt, pred, rules='motmetrics')['Car']
    assert mm_rules.mota == pytest.approx(0.0) and math.isnan(mm_rules.motp)
    with pytest.raises(ValueError, match='rules'):
        evaluate_mot(gt, pred, rules='clear')


def reference_waymo_mot(gt, pred, cutoff, thr=0.7):
    """The official walk, one cutoff, with plain dicts (a transcription of the rules)."""
    m_gp, m_pg = {}, {}
    misses = fps = mism = matches = 0
    for f in sorted(set(gt.frame_id.tolist()) | set(pred.frame_id.tolist())):
        g = np.flatnonzero(gt.frame_id == f)
        p = np.flatnonzero((pred.frame_id == f) & (pred.scores >= cutoff))
        iou = iou_3d(pred.boxes[p], gt.boxes[g]).astype(float) if len(p) and len(g) else \
            np.zeros((len(p), len(g)))
        gids, pids = gt.track_ids[g].tolist(), pred.track_ids[p].tolist()
        new = {}
        for o, h in m_gp.items():
            if o in gids and h in pids and iou[pids.index(h), gids.index(o)] >= thr:
                new[o] = h
        fg = [j for j, o in enumerate(gids) if o not in new]
        fp_ = [i for i, h in enumerate(pids) if h not in new.values()]
        if fg and fp_:
            sub = iou[np.ix_(fp_, fg)]
            r, c = linear_sum_assignment(np.where(sub >= thr, sub, 0), maximize=True)
            for a, b in zip(r, c):
                if sub[a, b] >= thr:
                    new[gids[fg[b]]] = pids[fp_[a]]
        matches += len(new)
        misses += len(gids) - len(new)
        fps += len(pids) - len(new)
        for o, h in new.items():
            mism += int(o in m_gp and m_gp[o] != h)
            mism += int(h in m_pg and m_pg[h] not in gids and m_pg[h] not in new)
        evict = [m_pg[h] for o, h in new.items() if h in m_pg and m_pg[h] not in new]
        m_gp.update(new)
        for o in evict:
            m_gp.pop(o, None)
        m_pg = {h: o for o, h in m_gp.items()}
    return misses, fps, mism, matches


@pytest.mark.parametrize('seed, spacing, sparse', [(3, 3.0, False), (3, 3.0, True),
                                                   (5, 1.5, True), (7, 1.0, True)])
def test_vectorised_walk_equals_per_cutoff_reference(seed, spacing, sparse):
    """Dense and sparse (class_pairs) IoU; 1–1.5 m spacing makes availability rows in which
    no GT is a star (every prediction reaches two GT)."""
    rng = np.random.default_rng(seed)
    n, objs = 25, 6
    frames, xs, ids, pf, px, pid, ps = [], [], [], [], [], [], []
    for f in range(n):
        for o in range(objs):
            if rng.random() < 0.9:
                frames.append(f)
                xs.append(o * spacing)  # 4 m long boxes: neighbours overlap → conflicts
                ids.append(o)
            for dup in range(2):
                if rng.random() < 0.6:
                    pf.append(f)
                    px.append(o * spacing + rng.normal(0, 0.4))
                    pid.append(int(rng.integers(0, 10)) * 10 + dup)
                    ps.append(float(rng.uniform(0, 1)))
    gt = tracks_set(frames, xs, ids, n_frames=n)
    pred = tracks_set(pf, px, pid, ps, n_frames=n)
    # one prediction per track id and frame (the official op ignores duplicates)
    key = pred.frame_id * 1000 + pred.track_ids
    _, first = np.unique(key, return_index=True)
    pred = pred.select(np.isin(np.arange(len(pred)), first))
    cutoffs = np.round(np.linspace(0, 1, 21), 2)
    from ctrl_plugin.evaluation.functional.detection import class_pairs
    from ctrl_plugin.evaluation.functional.mot import _count_waymo, _frames
    pairs = class_pairs(gt, pred, 0) if sparse else None
    counts = _count_waymo(_frames(gt, pred, 0, pairs), cutoffs, 0.7)
    total = 0
    for c, cut in enumerate(cutoffs):
        misses, fps, mism, matches = reference_waymo_mot(gt, pred, cut)
        assert (counts.misses[c], counts.fps[c], counts.mismatches[c], counts.matches[c]) == (
            misses, fps, mism, matches), f'cutoff {cut}'
        total += mism
    assert total > 0  # the case exercises switches


def test_inspection_counts():
    # 4 GT in frame 0; predictions: one exact (H-TP), one shifted 0.5 m (TP, not H-TP),
    # one far away (FP), GT #3 totally missed
    gt = tracks_set([0] * 4, [0.0, 10.0, 20.0, 30.0], [0, 1, 2, 3])
    pred = tracks_set([0] * 3, [0.0, 10.5, 60.0], [0, 1, 2], scores=[0.9, 0.8, 0.7])
    res = evaluate_inspection(gt, pred)['Car']
    assert res.num_gt == 4 and res.t_fn == 2  # GT at 20 and 30 overlap nothing
    assert res.h_tp == 1
    # recall reaches 50 % (2 of 4) only with both TPs: s50 = 0.8, so the FP (0.7) is not H-FP
    assert res.score_at_50_recall == pytest.approx(0.8) and res.h_fp == 0


def test_export_round_trip(tmp_path):
    gt = two_objects()
    gt.boxes[:, 6] = np.linspace(-3, 3, len(gt))
    path = export_npz(gt, str(tmp_path / 'gt.npz'))
    data = np.load(path)
    assert data['cls'].tolist() == [1] * len(gt)
    np.testing.assert_allclose(data['box'][:, 2], gt.boxes[:, 2] + gt.boxes[:, 5] / 2)
    assert len(np.unique(data['frame_id'])) == 10
    back = load_npz(path)
    np.testing.assert_allclose(back.boxes, gt.boxes)
    np.testing.assert_array_equal(back.track_ids, gt.track_ids)
    assert back.frame_keys == gt.frame_keys


def test_report_table_and_flat():
    gt = two_objects()
    rep = evaluate_all(gt, two_objects())
    flat = rep.flat()
    assert flat['Car/L2_3D_APH'] == pytest.approx(1.0) and flat['Car/MOTA'] == pytest.approx(1)
    assert math.isnan(flat['Pedestrian/L2_3D_AP'])
    table = rep.table('test')
    assert 'Car' in table and '100.00' in table
    assert evaluate_detection(gt, two_objects()).ap[('Car', 1)] == pytest.approx(1.0)


def test_id_flicker_golden():
    """Object 0: tracks 100 (frames 0–4), 101 (frame 5), 102 (6–19): two changes 1 frame
    apart → flicker. Object 1: 200 → 201 at frame 2, → 202 at frame 15 (13 frames apart) and
    a missed frame 8 (no change) → no flicker. Share 1 / 2."""
    from ctrl_plugin.evaluation.functional.mot import FLICKER_WINDOW, id_flicker
    n = 20
    gt = two_objects(n)
    frames, xs, ids = [], [], []
    for f in range(n):
        frames.append(f)
        xs.append(0.0)
        ids.append(100 if f < 5 else 101 if f == 5 else 102)
        if f != 8:
            frames.append(f)
            xs.append(20.0)
            ids.append(200 if f < 2 else 201 if f < 15 else 202)
    res = evaluate_mot(gt, tracks_set(frames, xs, ids, n_frames=n))['Car']
    assert res.num_objects == 2 and res.flicker == pytest.approx(0.5)
    assert res.flicker_pct == pytest.approx(50.0)
    assert evaluate_mot(gt, two_objects(n))['Car'].flicker == 0.0
    # the pure function: changes exactly FLICKER_WINDOW frames apart do not count
    g, t = np.array([0]), np.array([7])
    matches = [('s', 0, g, t), ('s', 1, g, t + 1), ('s', 1 + FLICKER_WINDOW, g, t + 2)]
    assert id_flicker(matches, 1) == 0.0
    matches[2] = ('s', FLICKER_WINDOW, g, t + 2)
    assert id_flicker(matches, 1) == 1.0
    assert np.isnan(id_flicker([], 0)) and id_flicker([], 3) == 0.0
