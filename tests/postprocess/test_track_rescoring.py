import numpy as np
import pytest

from ctrl_plugin.geometry import yaw_pose
from ctrl_plugin.postprocess import (
    FEATURES,
    TrackRescorer,
    crossfit_rescore,
    track_features,
    track_labels,
)
from ctrl_plugin.sequences import FrameData, write_sequence
from ctrl_plugin.structures import GTInstances, Track, TrackSet, TrackSource


def make_track(tid, n, x0=0.0, score=0.8, observed=None, label=0, seed=0):
    rng = np.random.default_rng(seed)
    boxes = np.array([[x0 + 0.5 * i, 0.0, 0.0, 4.5, 1.9, 1.6, 0.0] for i in range(n)])
    source = np.zeros(n, np.int8) if observed is None else np.where(
        np.arange(n) < observed, TrackSource.OBSERVED, TrackSource.FILLED).astype(np.int8)
    scores = np.clip(score + rng.normal(0, 0.05, n), 0.01, 0.99)
    return Track(tid, label, np.arange(n), boxes, scores, source)


def test_features_golden():
    t = make_track('a', 10, observed=4, score=0.5)
    f = dict(zip(FEATURES, track_features(t)))
    assert f['observed'] == 4 and f['observed_frac'] == pytest.approx(0.4)
    assert f['length'] == 10 and f['l'] == pytest.approx(4.5) and f['l_std'] == 0
    assert f['speed'] == pytest.approx(0.5) and f['max_gap'] == 1
    assert len(track_features(make_track('b', 1))) == len(FEATURES)  # one-box track


def test_labels_from_gt(tmp_path):
    frames = []
    for i in range(6):
        gt = GTInstances(np.array([[0.5 * i, 0.0, 0.0, 4.5, 1.9, 1.6, 0.0]]), [0], ['car'], [50])
        frames.append(FrameData(0.1 * i, yaw_pose(), np.zeros((4, 4), np.float32), gt, i))
    seq = write_sequence(tmp_path, 's', frames, {})
    ts = TrackSet('s', [make_track('on', 6), make_track('off', 6, x0=30.0),
                        make_track('ped', 6, label=1)], 6)
    assert track_labels(ts, seq).tolist() == [1, 0, 0]


def test_rescorer_separates_real_from_false_tracks():
    sets, labels = [], []
    for k in range(6):  # real: long, well observed; false: short, few observations
        real = [make_track(f'r{i}', 40, score=0.6, seed=10 * k + i) for i in range(5)]
        fake = [make_track(f'f{i}', 8, score=0.6, observed=2, seed=100 + 10 * k + i)
                for i in range(5)]
        sets.append(TrackSet(f's{k}', real + fake, 40))
        labels.append(np.r_[np.ones(5), np.zeros(5)].astype(int))
    model = TrackRescorer(max_iter=50).fit(sets, labels)
    p = model.track_scores(sets[0])
    assert p[:5].min() > 0.8 and p[5:].max() < 0.2
    out = model.rescore(sets[0])
    # product: each box keeps its relative score inside the track; boxes/frames unchanged
    np.testing.assert_allclose(out.tracks[0].scores, p[0] * sets[0].tracks[0].scores)
    np.testing.assert_array_equal(out.tracks[3].boxes_world, sets[0].tracks[3].boxes_world)
    flat = TrackRescorer(combine='track', max_iter=50).fit(sets, labels).rescore(sets[0])
    assert np.unique(flat.tracks[0].scores).size == 1
    # a class never seen in training keeps its observed-score mean
    ped = TrackSet('p', [make_track('p', 5, label=1, score=0.3)], 5)
    assert model.track_scores(ped)[0] == pytest.approx(ped.tracks[0].scores.mean())


def test_rescorer_errors():
    with pytest.raises(ValueError, match='combine'):
        TrackRescorer(combine='mean')
    ts = TrackSet('s', [make_track('a', 3)], 3)
    with pytest.raises(ValueError, match='1 tracks, 2 labels'):
        TrackRescorer().fit([ts], [np.array([1, 0])])
    with pytest.raises(ValueError, match='no tracks'):
        TrackRescorer().fit([TrackSet('e', [], 3)], [np.zeros(0, int)])
    one = TrackRescorer().fit([ts], [np.array([1])])  # one label value: a constant
    assert one.track_scores(ts).tolist() == [1.0]


def test_crossfit_scores_each_fold_with_a_model_of_the_others():
    sets, labels = [], []
    for k in range(4):  # fold 0: sequences 0, 2; fold 1: sequences 1, 3
        real = [make_track(f'r{i}', 30 + k, score=0.6, seed=10 * k + i) for i in range(4)]
        fake = [make_track(f'f{i}', 6 + k, score=0.6, observed=2, seed=50 + 10 * k + i)
                for i in range(4)]
        sets.append(TrackSet(f's{k}', real + fake, 40))
        labels.append(np.r_[np.ones(4), np.zeros(4)].astype(int))
    fit = crossfit_rescore(sets, labels, folds=2)
    for k in range(4):
        rest = [j for j in range(4) if j % 2 != k % 2]
        other = TrackRescorer().fit([sets[j] for j in rest], [labels[j] for j in rest])
        for a, b in zip(fit.rescored[k], other.rescore(sets[k])):
            np.testing.assert_allclose(a.scores, b.scores)
    everything = TrackRescorer().fit(sets, labels)
    np.testing.assert_allclose(fit.model.track_scores(sets[0]), everything.track_scores(sets[0]))
    with pytest.raises(ValueError, match='folds must be in'):
        crossfit_rescore(sets, labels, folds=5)
