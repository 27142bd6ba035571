"""Exact intersection area of rotated rectangles, batched, in plain torch (CPU and CUDA).

Why not mmcv's ``box_iou_rotated``: its polygon intersection is unstable for nearly
identical boxes — a yaw difference of 1e-7 rad or a shift of 1 µm returns IoU 0 for several
percent of pairs (measured; see ``tests/geometry/test_iou.py``) — and nearly identical boxes
are what tracking, TTA and evaluation produce all the time. Here each pair is clipped with
Sutherland–Hodgman in float64: rectangle A is clipped by the four half-planes of rectangle B,
with a small tolerance in the inside test so that coincident edges keep their vertices.

Shape shorthand: K pairs. Rectangles are ``(K, 5)`` ``(x, y, l, w, yaw)`` (metres, radians).
"""
import torch

_MAX_VERTS = 8  # a quadrilateral clipped by four half-planes has at most 8 vertices


def rect_corners(rect: torch.Tensor) -> torch.Tensor:
    """``(K, 4, 2)`` counter-clockwise corners of ``(K, 5)`` rectangles."""
    cos, sin = torch.cos(rect[:, 4]), torch.sin(rect[:, 4])
    hl, hw = rect[:, 2] / 2, rect[:, 3] / 2
    dx = torch.stack([hl, -hl, -hl, hl], dim=1)
    dy = torch.stack([hw, hw, -hw, -hw], dim=1)
    x = rect[:, None, 0] + dx * cos[:, None] - dy * sin[:, None]
    y = rect[:, None, 1] + dx * sin[:, None] + dy * cos[:, None]
    return torch.stack([x, y], dim=2)


def _cross(o: torch.Tensor, a: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    """z of ``(a - o) × (p - o)``; positive when ``p`` is left of the edge ``o → a``."""
    return (a[..., 0] - o[..., 0]) * (p[..., 1] - o[..., 1]) - \
        (a[..., 1] - o[..., 1]) * (p[..., 0] - o[..., 0])


def rect_intersection_area(rect_a: torch.Tensor, rect_b: torch.Tensor) -> torch.Tensor:
    """``(K,)`` area of ``rect_a[i] ∩ rect_b[i]`` (square metres), float64.

    Each pair is translated to ``rect_a``'s centre first, so far-from-origin coordinates keep
    their precision.
    """
    a = rect_a.double().clone()
    b = rect_b.double().clone()
    k = a.shape[0]
    if k == 0:
        return a.new_zeros(0)
    b[:, :2] -= a[:, :2]
    a[:, :2] = 0.0
    scale = torch.maximum(a[:, 2:4].max(dim=1).values, b[:, 2:4].max(dim=1).values)
    eps = (1e-9 * scale * scale)[:, None]
    poly = a.new_zeros((k, _MAX_VERTS, 2))
    poly[:, :4] = rect_corners(a)
    count = torch.full((k,), 4, dtype=torch.long, device=a.device)
    slots = torch.arange(_MAX_VERTS, device=a.device)
    clip = rect_corners(b)
    for j in range(4):
        e0, e1 = clip[:, j][:, None], clip[:, (j + 1) % 4][:, None]
        valid = slots[None] < count[:, None]
        nxt_idx = torch.where(slots[None] + 1 < count[:, None], slots[None] + 1,
                              torch.zeros_like(slots[None]))
        nxt = torch.gather(poly, 1, nxt_idx[..., None].expand(-1, -1, 2))
        side_cur = _cross(e0, e1, poly)
        side_nxt = _cross(e0, e1, nxt)
        cur_in = side_cur >= -eps
        nxt_in = side_nxt >= -eps
        denom = side_cur - side_nxt
        t = torch.where(denom.abs() > 0, side_cur / torch.where(denom == 0, 1.0, denom), 0.0)
        cross_pt = poly + t[..., None] * (nxt - poly)
        cand = torch.stack([poly, cross_pt], dim=2).reshape(k, 2 * _MAX_VERTS, 2)
        keep = torch.stack([cur_in & valid, (cur_in != nxt_in) & valid], dim=2).reshape(k, -1)
        order = torch.argsort((~keep).to(torch.int8), dim=1, stable=True)[:, :_MAX_VERTS]
        poly = torch.gather(cand, 1, order[..., None].expand(-1, -1, 2))
        count = keep.sum(dim=1).clamp(max=_MAX_VERTS)
    valid = slots[None] < count[:, None]
    nxt_idx = torch.where(slots[None] + 1 < count[:, None], slots[None] + 1,
                          torch.zeros_like(slots[None]))
    nxt = torch.gather(poly, 1, nxt_idx[..., None].expand(-1, -1, 2))
    twice = poly[..., 0] * nxt[..., 1] - poly[..., 1] * nxt[..., 0]
    area = 0.5 * (twice * valid).sum(dim=1)
    return area.clamp(min=0.0)
