"""Exact intersection area of rotated rectangles, batched (numpy on CPU, torch on CUDA).

Why not mmcv's ``box_iou_rotated``: its polygon intersection is unstable for nearly
identical boxes — a yaw difference of 1e-7 rad or a shift of 1 µm returns IoU 0 for several
percent of pairs (measured; see ``tests/geometry/test_polygon.py``) — and nearly identical
boxes are what tracking, TTA and evaluation produce all the time. Here each pair is clipped
with Sutherland–Hodgman in float64: rectangle A is clipped by the four half-planes of
rectangle B, with a small tolerance in the inside test so that coincident edges keep their
vertices. On CPU a numba-compiled loop does it pair by pair (no per-call array overhead; the
vectorised numpy version is the fallback without numba); CUDA tensors use the same vectorised
code in torch.

Shape shorthand: K pairs. Rectangles are ``(K, 5)`` ``(x, y, l, w, yaw)`` (metres, radians).
"""
import numpy as np
import torch

_MAX_VERTS = 8  # a quadrilateral clipped by four half-planes has at most 8 vertices


class _Numpy:
    """The few array operations the clipping needs, for numpy."""

    float64 = np.float64

    @staticmethod
    def gather(arr, idx):
        return arr[np.arange(arr.shape[0])[:, None], idx]

    @staticmethod
    def argsort_stable(x):
        return np.argsort(x, axis=1, kind='stable')

    stack, where, zeros, arange, cos, sin, maximum = (
        staticmethod(np.stack), staticmethod(np.where), staticmethod(np.zeros),
        staticmethod(np.arange), staticmethod(np.cos), staticmethod(np.sin),
        staticmethod(np.maximum))


class _Torch:
    """The same operations for torch tensors on ``device``."""

    def __init__(self, device) -> None:
        self.device = device
        self.float64 = torch.float64

    @staticmethod
    def gather(arr, idx):
        return torch.gather(arr, 1, idx[..., None].expand(-1, -1, arr.shape[-1]))

    @staticmethod
    def argsort_stable(x):
        return torch.argsort(x, dim=1, stable=True)

    def zeros(self, shape, dtype=None):
        return torch.zeros(shape, dtype=dtype or torch.float64, device=self.device)

    def arange(self, n):
        return torch.arange(n, device=self.device)

    stack, where, cos, sin, maximum = (staticmethod(torch.stack), staticmethod(torch.where),
                                       staticmethod(torch.cos), staticmethod(torch.sin),
                                       staticmethod(torch.maximum))


def rect_corners(rect, xp=_Numpy):
    """``(K, 4, 2)`` counter-clockwise corners of ``(K, 5)`` rectangles."""
    cos, sin = xp.cos(rect[:, 4]), xp.sin(rect[:, 4])
    hl, hw = rect[:, 2] / 2, rect[:, 3] / 2
    dx = xp.stack([hl, -hl, -hl, hl], 1)
    dy = xp.stack([hw, hw, -hw, -hw], 1)
    x = rect[:, None, 0] + dx * cos[:, None] - dy * sin[:, None]
    y = rect[:, None, 1] + dx * sin[:, None] + dy * cos[:, None]
    return xp.stack([x, y], 2)


def _cross(o, a, p):
    """z of ``(a - o) × (p - o)``; positive when ``p`` is left of the edge ``o → a``."""
    return (a[..., 0] - o[..., 0]) * (p[..., 1] - o[..., 1]) - \
        (a[..., 1] - o[..., 1]) * (p[..., 0] - o[..., 0])


def _clip_area(a, b, xp):
    """Intersection areas of aligned float64 rectangles ``a``, ``b`` centred on ``a``."""
    k = a.shape[0]
    scale = xp.maximum(a[:, 2:4].max(1), b[:, 2:4].max(1))
    eps = (1e-9 * scale * scale)[:, None]
    poly = xp.zeros((k, _MAX_VERTS, 2))
    poly[:, :4] = rect_corners(a, xp)
    count = xp.zeros((k,), dtype=int if xp is _Numpy else torch.long) + 4
    slots = xp.arange(_MAX_VERTS)[None]
    clip = rect_corners(b, xp)
    for j in range(4):
        e0, e1 = clip[:, j][:, None], clip[:, (j + 1) % 4][:, None]
        valid = slots < count[:, None]
        nxt = xp.gather(poly, xp.where(slots + 1 < count[:, None], slots + 1, 0 * slots))
        side_cur, side_nxt = _cross(e0, e1, poly), _cross(e0, e1, nxt)
        cur_in, nxt_in = side_cur >= -eps, side_nxt >= -eps
        denom = side_cur - side_nxt
        t = xp.where(denom != 0, side_cur / xp.where(denom == 0, 1.0, denom), 0.0)
        cand = xp.stack([poly, poly + t[..., None] * (nxt - poly)], 2).reshape(k, -1, 2)
        keep = xp.stack([cur_in & valid, (cur_in != nxt_in) & valid], 2).reshape(k, -1)
        order = xp.argsort_stable(1 - keep.astype(np.int8) if xp is _Numpy
                                  else (~keep).to(torch.int8))[:, :_MAX_VERTS]
        poly = xp.gather(cand, order)
        count = keep.sum(1)
    count = count.clip(max=_MAX_VERTS) if xp is _Numpy else count.clamp(max=_MAX_VERTS)
    valid = slots < count[:, None]
    nxt = xp.gather(poly, xp.where(slots + 1 < count[:, None], slots + 1, 0 * slots))
    twice = poly[..., 0] * nxt[..., 1] - poly[..., 1] * nxt[..., 0]
    area = 0.5 * (twice * valid).sum(1)
    return area.clip(min=0.0) if xp is _Numpy else area.clamp(min=0.0)


try:
    import numba
except ImportError:  # pragma: no cover - numba ships with mmdet3d's dependencies
    numba = None


def _clip_area_scalar(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """The same clipping, one pair at a time in compiled loops (numba): no per-call array
    overhead, which dominates for the few hundred pairs of a tracking step."""
    for k in range(a.shape[0]):
        poly = np.zeros((_MAX_VERTS + 1, 2))
        new = np.zeros((_MAX_VERTS + 1, 2))
        clip = np.zeros((4, 2))
        for rect, dst in ((a[k], poly), (b[k], clip)):
            c, s = np.cos(rect[4]), np.sin(rect[4])
            hl, hw = rect[2] / 2, rect[3] / 2
            for i, (dx, dy) in enumerate(((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))):
                dst[i, 0] = rect[0] + dx * c - dy * s
                dst[i, 1] = rect[1] + dx * s + dy * c
        scale = max(a[k, 2], a[k, 3], b[k, 2], b[k, 3])
        eps = 1e-9 * scale * scale
        n = 4
        for j in range(4):
            ox, oy = clip[j, 0], clip[j, 1]
            ex, ey = clip[(j + 1) % 4, 0] - ox, clip[(j + 1) % 4, 1] - oy
            m = 0
            for i in range(n):
                px, py = poly[i, 0], poly[i, 1]
                qx, qy = poly[(i + 1) % n, 0], poly[(i + 1) % n, 1]
                sp = ex * (py - oy) - ey * (px - ox)
                sq = ex * (qy - oy) - ey * (qx - ox)
                p_in, q_in = sp >= -eps, sq >= -eps
                if p_in and m <= _MAX_VERTS:
                    new[m, 0], new[m, 1] = px, py
                    m += 1
                if p_in != q_in and m <= _MAX_VERTS:
                    t = sp / (sp - sq) if sp != sq else 0.0
                    new[m, 0], new[m, 1] = px + t * (qx - px), py + t * (qy - py)
                    m += 1
            n = min(m, _MAX_VERTS)
            for i in range(n):
                poly[i, 0], poly[i, 1] = new[i, 0], new[i, 1]
            if n == 0:
                break
        area = 0.0
        for i in range(n):
            area += poly[i, 0] * poly[(i + 1) % n, 1] - poly[i, 1] * poly[(i + 1) % n, 0]
        out[k] = max(0.5 * area, 0.0)


if numba is not None:
    _clip_area_scalar = numba.njit(cache=True)(_clip_area_scalar)


def rect_intersection_area(rect_a, rect_b):
    """``(K,)`` float64 area of ``rect_a[i] ∩ rect_b[i]`` (square metres).

    Accepts numpy arrays or tensors (returned as the same kind, on the same device). Each
    pair is translated to ``rect_a``'s centre first, so far-from-origin coordinates keep their
    precision.
    """
    is_tensor = isinstance(rect_a, torch.Tensor)
    on_cuda = is_tensor and rect_a.is_cuda
    if on_cuda:
        xp = _Torch(rect_a.device)
        a, b = rect_a.double().clone(), rect_b.double().clone()
    else:
        xp = _Numpy
        a = (rect_a.detach().cpu().numpy() if is_tensor else np.asarray(rect_a)).astype(
            np.float64, copy=True)
        b = (rect_b.detach().cpu().numpy() if isinstance(rect_b, torch.Tensor)
             else np.asarray(rect_b)).astype(np.float64, copy=True)
    if a.shape[0] == 0:
        area = xp.zeros((0,))
    else:
        b[:, :2] -= a[:, :2]
        a[:, :2] = 0.0
        if xp is _Numpy and numba is not None:
            area = np.empty(a.shape[0])
            _clip_area_scalar(a, b, area)
        else:
            area = _clip_area(a, b, xp)
    if is_tensor and not on_cuda:
        return torch.from_numpy(area)
    return area
