"""Connected components of the BEV radius graph (FSD's instance grouping, docs/design.md "FSD").

Points ``xy (N, 2)`` (metres, any one frame) with a sample index ``batch (N,)`` int64; two
points are linked when they belong to the same sample and their BEV distance is **strictly**
below ``radius``. The candidate pairs come from a grid hash (cell = ``radius``, the 3 × 3
neighbouring cells), never a dense ``N × N`` matrix; memory grows with the number of close
pairs. Component ids are compact ``0 … K−1`` and ordered by the smallest point index of each
component (so both back ends give the same ids), unique across the batch.

Back ends: ``'scipy'`` (CPU: ``scipy.sparse.csgraph.connected_components`` on the edge list)
and ``'propagate'`` (any device: min-label propagation with ``scatter_reduce('amin')`` and
pointer jumping until stable); ``'auto'`` picks scipy for CPU tensors.
"""
from typing import NamedTuple, Tuple

import numpy as np
import torch


class Components(NamedTuple):
    """Result of :func:`connected_components_bev`: ``labels (N,)`` int64 component of every
    point (same device as the input) and the number of components."""

    labels: torch.Tensor
    num: int


def radius_pairs_bev(xy: torch.Tensor, batch: torch.Tensor, radius: float
                     ) -> Tuple[torch.Tensor, torch.Tensor]:
    """Index pairs ``(i, j)``, ``i < j``, of points of the same sample closer than ``radius``
    in BEV (strict), found through a grid hash of cell size ``radius``."""
    if radius <= 0:
        raise ValueError(f'radius must be > 0, got {radius}')
    n = xy.shape[0]
    empty = torch.zeros(0, dtype=torch.int64, device=xy.device)
    if n < 2:
        return empty, empty
    cell = torch.floor(xy.double() / radius).long()
    cell = cell - cell.min(dim=0).values + 1  # >= 1, so neighbours at -1 stay >= 0
    w = int(cell[:, 0].max()) + 2
    h = int(cell[:, 1].max()) + 2
    key = (batch.long() * w + cell[:, 0]) * h + cell[:, 1]
    order = torch.argsort(key)
    skey = key[order]
    rows, cols = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            want = (batch.long() * w + cell[:, 0] + dx) * h + cell[:, 1] + dy
            lo = torch.searchsorted(skey, want)
            hi = torch.searchsorted(skey, want, right=True)
            count = hi - lo
            i = torch.repeat_interleave(torch.arange(n, device=xy.device), count)
            start = torch.repeat_interleave(lo, count)
            offs = torch.arange(int(count.sum()), device=xy.device) - torch.repeat_interleave(
                torch.cumsum(count, 0) - count, count)
            rows.append(i)
            cols.append(order[start + offs])
    i, j = torch.cat(rows), torch.cat(cols)
    keep = i < j
    i, j = i[keep], j[keep]
    d = xy[i] - xy[j]
    close = (d * d).sum(dim=1) < radius * radius
    return i[close], j[close]


def connected_components_bev(xy: torch.Tensor, batch: torch.Tensor, radius: float,
                             method: str = 'auto') -> Components:
    """Components of the radius graph (see module docstring)."""
    if method not in ('auto', 'scipy', 'propagate'):
        raise ValueError(f"method must be 'auto', 'scipy' or 'propagate', got {method!r}")
    if xy.ndim != 2 or xy.shape[1] != 2 or batch.shape != xy.shape[:1]:
        raise ValueError(f'xy must be (N, 2) and batch (N,), got {tuple(xy.shape)} and '
                         f'{tuple(batch.shape)}')
    n = xy.shape[0]
    if n == 0:
        return Components(torch.zeros(0, dtype=torch.int64, device=xy.device), 0)
    i, j = radius_pairs_bev(xy, batch, radius)
    if method == 'scipy' or (method == 'auto' and xy.device.type == 'cpu'):
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        ii, jj = i.cpu().numpy(), j.cpu().numpy()
        graph = coo_matrix((np.ones(len(ii), np.int8), (ii, jj)), shape=(n, n))
        num, labels = connected_components(graph, directed=False)
        return Components(torch.as_tensor(labels, dtype=torch.int64, device=xy.device),
                          int(num))
    label = torch.arange(n, device=xy.device)
    while True:
        new = label.clone()
        new = new.scatter_reduce(0, i, label[j], reduce='amin')
        new = new.scatter_reduce(0, j, label[i], reduce='amin')
        new = new[new]  # pointer jumping
        if torch.equal(new, label):
            break
        label = new
    roots, labels = torch.unique(label, return_inverse=True)  # sorted: by smallest index
    return Components(labels, int(roots.numel()))
