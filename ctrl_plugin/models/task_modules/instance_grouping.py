"""FSD's instance grouping (docs/design.md "FSD"): foreground points become clusters by the
connected components of their voted centres, per class and sample. Pure torch (+ scipy for
the components on CPU), no registry.

Entries are (point, class) pairs — a point foreground for two classes appears twice — with
``voted (N, 3)`` centres (point + decoded vote, metres, ego frame), ``batch (N,)`` sample and
``labels (N,)`` class. Per class ``c``: the voted centres are voxelized with
``voxel_sizes[c]`` (x, y, z metres; z ≥ the range height makes it BEV) from the range
minimum; entries in voxels with fewer than ``min_points`` entries are dropped (all kept if
that would drop every entry of the class); the voxel means are the graph nodes; nodes of the
same sample closer than ``distances[c]`` in BEV (strict) are linked
(:func:`~ctrl_plugin.geometry.clustering.connected_components_bev`, never a dense matrix).
A cluster is one component: its key is (class, sample, component), its centre the mean voted
centre of its entries.
"""
from typing import NamedTuple, Sequence

import torch

from ...geometry.clustering import connected_components_bev
from ..backbones.voxelize import voxelize
from ..segment_ops import segment_mean


class Clusters(NamedTuple):
    """Grouping result. Per kept entry: ``entry (M,)`` index into the input entries and
    ``cluster (M,)`` in ``[0, K)``; per cluster: ``centres (K, 3)``, ``batch (K,)``,
    ``labels (K,)``."""

    entry: torch.Tensor
    cluster: torch.Tensor
    centres: torch.Tensor
    batch: torch.Tensor
    labels: torch.Tensor

    @property
    def num(self) -> int:
        """Number of clusters ``K``."""
        return int(self.centres.shape[0])


def group_instances(voted: torch.Tensor, batch: torch.Tensor, labels: torch.Tensor,
                    voxel_sizes: Sequence[Sequence[float]], distances: Sequence[float],
                    point_cloud_range: Sequence[float], min_points: int = 2) -> Clusters:
    """Clusters of the entries (see module docstring)."""
    dev = voted.device
    entries, clusters, centres, cbatch, clabels = [], [], [], [], []
    offset = 0
    for c, (size, dist) in enumerate(zip(voxel_sizes, distances)):
        sel = torch.nonzero(labels == c).flatten()
        if not len(sel):
            continue
        vox = voxelize(voted[sel], voted[sel], batch[sel], size, point_cloud_range)
        ok = vox.point_voxel >= 0
        if min_points > 1 and ok.any():
            count = torch.bincount(vox.point_voxel[ok], minlength=vox.coords.shape[0])
            dense = ok.clone()
            dense[ok] = count[vox.point_voxel[ok]] >= min_points
            if dense.any():
                ok = dense
        if not ok.any():
            continue
        # re-number the voxels that keep entries
        used, node = torch.unique(vox.point_voxel[ok], return_inverse=True)
        node_xyz = segment_mean(voted[sel[ok]], node, len(used))
        node_batch = vox.coords[used, 0].long()
        comp = connected_components_bev(node_xyz[:, :2], node_batch, float(dist))
        cl = comp.labels[node]
        idx = sel[ok]
        entries.append(idx)
        clusters.append(cl + offset)
        centres.append(segment_mean(voted[idx], cl, comp.num))
        cb = torch.zeros(comp.num, dtype=torch.int64, device=dev)
        cb[comp.labels] = node_batch
        cbatch.append(cb)
        clabels.append(torch.full((comp.num,), c, dtype=torch.int64, device=dev))
        offset += comp.num
    if not entries:
        empty = torch.zeros(0, dtype=torch.int64, device=dev)
        return Clusters(empty, empty, voted.new_zeros((0, 3)), empty, empty)
    return Clusters(torch.cat(entries), torch.cat(clusters), torch.cat(centres),
                    torch.cat(cbatch), torch.cat(clabels))
