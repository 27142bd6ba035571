"""Moves a collated batch of tracks to the model's device (CPU or CUDA)."""
import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseDataPreprocessor


@MODELS.register_module()
class TrackDataPreprocessor(BaseDataPreprocessor):
    """Input: the dict of :func:`~ctrl_plugin.datasets.transforms.collate_tracks`; output:
    ``{'inputs': {tensor name: tensor on the device}, 'data_samples': [per-track metas]}``."""

    def forward(self, data: dict, training: bool = False) -> dict:
        """Cast and move (float tensors keep float32)."""
        inputs = {k: v.to(self.device, non_blocking=True) for k, v in data.items()
                  if isinstance(v, torch.Tensor)}
        return dict(inputs=inputs, data_samples=data.get('metas', []))
