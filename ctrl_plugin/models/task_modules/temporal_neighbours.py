"""Neighbouring proposals of the same track, and their geometry relative to a proposal.

Pure torch. Proposals of a batch are the concatenated proposals of its tracks
(``proposal_batch (F,)`` track index, frames increasing within each track, the batch layout
of :func:`~ctrl_plugin.datasets.transforms.collate_tracks`). Boxes are LiDAR
``(x, y, z_bottom, l, w, h, yaw)`` in the track's reference pose (metres, radians).
"""
from typing import NamedTuple

import torch

from .box_coder import encode


class NeighbourPairs(NamedTuple):
    """``centre (K,)`` and ``neighbour (K,)`` proposal indices (int64) of the same track,
    ``step (K,)`` = neighbour − centre position inside the track (−window … window)."""

    centre: torch.Tensor
    neighbour: torch.Tensor
    step: torch.Tensor


def temporal_neighbours(proposal_batch: torch.Tensor, window: int) -> NeighbourPairs:
    """All pairs (i, j) of proposals of the same track with ``|j − i| ≤ window`` positions
    (``i == j`` included), grouped by ``i``."""
    num = proposal_batch.numel()
    device = proposal_batch.device
    steps = torch.arange(-window, window + 1, device=device)
    centre = torch.arange(num, device=device)[:, None].expand(num, steps.numel())
    neighbour = centre + steps[None, :]
    valid = (neighbour >= 0) & (neighbour < num)
    valid &= proposal_batch[neighbour.clamp(0, max(num - 1, 0))] == proposal_batch[centre]
    return NeighbourPairs(centre[valid], neighbour[valid], steps[None, :].expand_as(
        centre)[valid])


def relative_boxes(boxes: torch.Tensor, centre: torch.Tensor,
                   neighbour: torch.Tensor) -> torch.Tensor:
    """``(K, 9)``: the neighbour box coded relative to the centre box with the refiner's box
    coder (:func:`~ctrl_plugin.models.task_modules.box_coder.encode`: centre offsets / BEV
    diagonal, z offset / height, log size ratios, yaw difference) plus ``sin`` and ``cos`` of
    the yaw difference — the same space as the regression target, so averaging neighbours is
    a linear function of these features."""
    rel = encode(boxes[neighbour], boxes[centre])
    return torch.cat([rel, torch.sin(rel[:, 6:7]), torch.cos(rel[:, 6:7])], dim=1)
