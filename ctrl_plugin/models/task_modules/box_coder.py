"""Residual box coding of the refiner (FSD / PartA2 style), pure torch.

Boxes are LiDAR ``(…, 7)`` ``(x, y, z_bottom, l, w, h, yaw)`` in one frame. With ``d`` the
proposal's BEV diagonal ``√(l² + w²)`` and geometric centres ``z_c = z + h / 2``:

``δx = (x_g − x_p) / d``, ``δy = (y_g − y_p) / d``, ``δz = (z_cg − z_cp) / h_p``,
``δl = log(l_g / l_p)``, ``δw = log(w_g / w_p)``, ``δh = log(h_g / h_p)``,
``δθ = wrap(θ_g − θ_p)`` to ``[−π, π)``.

:func:`decode` inverts :func:`encode` exactly (up to the yaw period).
"""
import torch

from ...geometry import wrap_yaw


def encode(gt: torch.Tensor, proposals: torch.Tensor) -> torch.Tensor:
    """Residual targets ``(…, 7)`` of ``gt`` boxes relative to ``proposals``."""
    diag = torch.sqrt(proposals[..., 3] ** 2 + proposals[..., 4] ** 2).clamp(min=1e-3)
    zc_g = gt[..., 2] + gt[..., 5] / 2
    zc_p = proposals[..., 2] + proposals[..., 5] / 2
    size_p = proposals[..., 3:6].clamp(min=1e-3)
    return torch.stack([
        (gt[..., 0] - proposals[..., 0]) / diag,
        (gt[..., 1] - proposals[..., 1]) / diag,
        (zc_g - zc_p) / size_p[..., 2],
        *torch.log(gt[..., 3:6].clamp(min=1e-3) / size_p).unbind(-1),
        wrap_yaw(gt[..., 6] - proposals[..., 6]),
    ], dim=-1)


def decode(deltas: torch.Tensor, proposals: torch.Tensor) -> torch.Tensor:
    """Boxes ``(…, 7)`` from residuals and their proposals (the inverse of :func:`encode`)."""
    diag = torch.sqrt(proposals[..., 3] ** 2 + proposals[..., 4] ** 2).clamp(min=1e-3)
    size_p = proposals[..., 3:6].clamp(min=1e-3)
    size = size_p * torch.exp(deltas[..., 3:6])
    zc = proposals[..., 2] + proposals[..., 5] / 2 + deltas[..., 2] * size_p[..., 2]
    yaw = wrap_yaw(proposals[..., 6] + deltas[..., 6])
    return torch.stack([proposals[..., 0] + deltas[..., 0] * diag,
                        proposals[..., 1] + deltas[..., 1] * diag,
                        zc - size[..., 2] / 2, size[..., 0], size[..., 1], size[..., 2], yaw],
                       dim=-1)
