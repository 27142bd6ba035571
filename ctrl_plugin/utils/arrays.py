"""Conversions of mmdet3d/torch values to numpy (used at the mmdet3d boundaries)."""
import numpy as np


def to_numpy(value) -> np.ndarray:
    """``LiDARInstance3DBoxes`` (its ``.tensor``), tensors (detached, on CPU) or array-likes
    as a numpy array."""
    if hasattr(value, 'tensor'):
        value = value.tensor
    if hasattr(value, 'detach'):
        value = value.detach().cpu().numpy()
    return np.asarray(value)
