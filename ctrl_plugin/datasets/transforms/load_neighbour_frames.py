"""``LoadNeighbourFrames``: the offline detector's multi-frame input (a thin adapter over
:mod:`ctrl_plugin.sequences.neighbour_frames`)."""
from typing import Optional, Sequence, Union

import numpy as np
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS
from mmdet3d.structures.points import LiDARPoints

from ...sequences.neighbour_frames import frame_dropout, to_key_frame


@TRANSFORMS.register_module()
class LoadNeighbourFrames(BaseTransform):
    """Append the sample's ``neighbour_frames`` (set by ``SequenceFrameDataset(
    neighbour_offsets=…)``) to the key frame's ``points`` (from ``LoadPointsFromFile``), all
    in the key frame's ego frame, with a signed time channel in seconds as the last column
    (key frame 0, past < 0, future > 0).

    Args:
        load_dim: float32 columns stored per point in the neighbours' files.
        use_dim: columns kept (an int ``k``: the first ``k``; must match the key frame's
            ``LoadPointsFromFile.use_dim``).
        dropout_prob, dropout_fraction: frame dropout (training): with probability
            ``dropout_prob`` per sample a random ``dropout_fraction`` of the neighbours is
            dropped; the key frame never. Set ``dropout_prob=0`` in test pipelines (no dropout
            at test, as the paper).
        remove_close: drop neighbour points within this radius (metres, BEV) of their own
            sensor (0: keep all; SST uses 5 m for sweeps).
        seed: seed of the dropout draws (None: NumPy's global generator, which mmengine's
            ``randomness`` seeds in every worker, as mmdet3d's random transforms).

    Adds ``results['points']`` with one more column (``attribute_dims['time']``) and
    ``results['num_neighbour_frames']``.
    """

    def __init__(self, *, load_dim: int = 5, use_dim: Union[int, Sequence[int]] = 5,
                 dropout_prob: float = 0.2, dropout_fraction: float = 0.5,
                 remove_close: float = 0.0, seed: Optional[int] = None) -> None:
        if not 0.0 <= dropout_prob <= 1.0 or not 0.0 <= dropout_fraction <= 1.0:
            raise ValueError('LoadNeighbourFrames: dropout_prob and dropout_fraction must be '
                             f'in [0, 1], got {dropout_prob}, {dropout_fraction}')
        self.load_dim = int(load_dim)
        self.use_dim = list(range(use_dim)) if isinstance(use_dim, int) else list(use_dim)
        if max(self.use_dim) >= self.load_dim:
            raise ValueError(f'LoadNeighbourFrames: use_dim {self.use_dim} outside the '
                             f'{self.load_dim} stored columns')
        self.dropout_prob, self.dropout_fraction = float(dropout_prob), float(dropout_fraction)
        self.remove_close = float(remove_close)
        self.rng = np.random.default_rng(seed) if seed is not None else np.random

    def _load(self, path: str) -> np.ndarray:
        raw = np.fromfile(path, dtype=np.float32)
        if raw.size % self.load_dim:
            raise ValueError(f'LoadNeighbourFrames: {path}: {raw.size} floats is not a multiple '
                             f'of load_dim={self.load_dim}')
        pts = raw.reshape(-1, self.load_dim)[:, self.use_dim]
        if self.remove_close > 0:
            pts = pts[np.hypot(pts[:, 0], pts[:, 1]) >= self.remove_close]
        return pts

    def transform(self, results: dict) -> dict:
        """Load, move and stack the neighbours (see the class docstring)."""
        if 'neighbour_frames' not in results:
            raise KeyError('LoadNeighbourFrames: the sample has no "neighbour_frames" (build '
                           'the dataset with SequenceFrameDataset(neighbour_offsets=...))')
        key = results['points']
        key_np = key.tensor.numpy()
        if key_np.shape[1] != len(self.use_dim):
            raise ValueError(f'LoadNeighbourFrames: key-frame points have {key_np.shape[1]} '
                             f'columns, use_dim keeps {len(self.use_dim)}')
        neighbours = results['neighbour_frames']
        keep = frame_dropout(len(neighbours), self.rng, self.dropout_prob,
                             self.dropout_fraction)
        key_pose, key_t = np.asarray(results['ego2global']), float(results['timestamp'])
        parts = [np.concatenate([key_np, np.zeros((len(key_np), 1), np.float32)], axis=1)]
        for nb, k in zip(neighbours, keep):
            if k:
                parts.append(to_key_frame(self._load(nb['lidar_path']), nb['ego2world'],
                                          key_pose, float(nb['timestamp']) - key_t))
        merged = np.concatenate(parts)
        dims = dict(key.attribute_dims or {})
        dims['time'] = merged.shape[1] - 1
        results['points'] = LiDARPoints(merged, points_dim=merged.shape[1],
                                        attribute_dims=dims)
        results['num_neighbour_frames'] = int(keep.sum())
        return results
