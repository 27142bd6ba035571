import math

import numpy as np
import torch
from mmcv.ops import box_iou_rotated

from ctrl_plugin.geometry.polygon import rect_corners, rect_intersection_area


def rects(rng, n, spread=2.0):
    return torch.tensor(np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(1, 5, n),
                              rng.uniform(0.5, 2.5, n), rng.uniform(-math.pi, math.pi, n)])


def test_agrees_with_mmcv_on_generic_pairs():
    rng = np.random.default_rng(0)
    a, b = rects(rng, 3000), rects(rng, 3000)
    ours = rect_intersection_area(a, b)
    iof = box_iou_rotated(a.float(), b.float(), mode='iof', aligned=True).double()
    ref = iof * a[:, 2] * a[:, 3]
    # the kernel is right on generic inputs; allow its rare degenerate failures
    close = (ours - ref).abs() < 1e-3
    assert close.float().mean() > 0.995


def test_closed_forms_and_properties():
    unit = torch.tensor([[0.0, 0.0, 2.0, 2.0, 0.0]])
    assert rect_intersection_area(unit, unit).item() == 4.0
    half = torch.tensor([[1.0, 0.0, 2.0, 2.0, 0.0]])
    assert abs(rect_intersection_area(unit, half).item() - 2.0) < 1e-12
    far = torch.tensor([[10.0, 0.0, 2.0, 2.0, 0.3]])
    assert rect_intersection_area(unit, far).item() == 0.0
    rng = np.random.default_rng(1)
    a, b = rects(rng, 500), rects(rng, 500)
    torch.testing.assert_close(rect_intersection_area(a, b), rect_intersection_area(b, a))
    # contained rectangle: intersection is its own area
    small = a.clone()
    small[:, 2:4] *= 0.5
    torch.testing.assert_close(rect_intersection_area(a, small), small[:, 2] * small[:, 3])


def test_near_identical_pairs_are_stable():
    rng = np.random.default_rng(2)
    a = rects(rng, 5000, spread=0.0)
    area = a[:, 2] * a[:, 3]
    for dyaw, shift in ((1e-7, 0.0), (1e-6, 0.0), (0.0, 1e-6), (0.0, 1e-4), (math.pi, 0.0)):
        b = a.clone()
        b[:, 4] += dyaw
        b[:, 0] += shift
        ratio = rect_intersection_area(a, b) / area
        assert ratio.min() > 0.999, (dyaw, shift)


def test_corners_ccw():
    c = rect_corners(np.array([[0.0, 0.0, 4.0, 2.0, 0.0]]))[0]
    c = torch.as_tensor(c)
    torch.testing.assert_close(c, torch.tensor([[2.0, 1.0], [-2.0, 1.0], [-2.0, -1.0],
                                                [2.0, -1.0]], dtype=c.dtype))
