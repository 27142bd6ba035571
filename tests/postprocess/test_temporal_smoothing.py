import math

import numpy as np

from ctrl_plugin.postprocess import smooth_track
from ctrl_plugin.structures import Track


def test_smoothing_removes_noise_keeps_constant_track():
    rng = np.random.default_rng(0)
    n = 40
    truth = np.c_[np.arange(n) * 1.0, np.zeros((n, 2)), np.full((n, 3), (4.5, 1.9, 1.6)),
                  np.full(n, 0.3)]
    noisy = truth.copy()
    noisy[:, :2] += rng.normal(0, 0.3, (n, 2))
    noisy[:, 3:6] *= rng.uniform(0.9, 1.1, (n, 3))
    noisy[:, 6] += rng.normal(0, 0.1, n)
    noisy[5, 6] += math.pi  # a heading flip
    out = smooth_track(Track('a', 0, np.arange(n), noisy, np.ones(n)), window=5)
    inner = slice(3, n - 3)
    assert (np.abs(out.boxes_world[inner, 1]).mean() < np.abs(noisy[inner, 1]).mean())
    assert np.allclose(out.boxes_world[:, 3:6], out.boxes_world[0, 3:6])  # one size
    # the flipped frame keeps its own direction, the others stay near 0.3
    assert np.cos(out.boxes_world[5, 6] - (0.3 + math.pi)) > 0.9
    assert np.all(np.cos(np.delete(out.boxes_world[:, 6], 5) - 0.3) > 0.95)
    clean = smooth_track(Track('b', 0, np.arange(n), truth, np.ones(n)))
    np.testing.assert_allclose(clean.boxes_world, truth, atol=1e-9)


def test_one_frame_track():
    box = np.array([[1.0, 2.0, 0.0, 4.0, 2.0, 1.5, 0.1]])
    out = smooth_track(Track('a', 0, [3], box, [0.5]))
    np.testing.assert_allclose(out.boxes_world, box)
