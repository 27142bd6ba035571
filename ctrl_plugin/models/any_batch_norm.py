"""``AnyBatchNorm1d``: ``nn.BatchNorm1d`` that also trains on a batch of one row.

Input ``(N, C)`` (or ``(N, C, L)``) features; output the same shape. With ``N ≥ 2`` rows (or
``N·L ≥ 2``) in training, or in eval, it is exactly ``nn.BatchNorm1d`` (same parameters,
buffers and state-dict keys, so FSD checkpoints load both ways). A training batch with a
single value per channel has no batch variance: torch refuses it (``Expected more than 1
value per channel when training``). Here such a batch is normalised by the **running**
statistics, as in eval, and leaves them unchanged; the affine weight and bias still get
gradients. This happens when a sparse UNet's deepest level holds one voxel (a small data set,
one track with one point, the last batch of an epoch) and costs nothing elsewhere.
"""
import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn


@MODELS.register_module(name='AnyBN1d')
class AnyBatchNorm1d(nn.BatchNorm1d):
    """``nn.BatchNorm1d(num_features, eps, momentum, affine, track_running_stats)``; a
    training batch with one value per channel uses the running statistics (needs
    ``track_running_stats=True``, the default). Config type: ``'AnyBN1d'``."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalise ``x (N, C[, L])``; see the class docstring for ``N·L == 1``."""
        single = x.dim() >= 2 and x.numel() == x.shape[1]
        if not (self.training and single and self.track_running_stats):
            return super().forward(x)
        return F.batch_norm(x, self.running_mean, self.running_var, self.weight, self.bias,
                            training=False, momentum=0.0, eps=self.eps)
