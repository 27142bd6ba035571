"""Bird's-eye-view pictures of points and boxes (matplotlib, no display needed).

Coordinates: whatever frame the caller passes (ego frame for a sequence frame); metres, x to
the right, y up. Boxes are LiDAR ``(N, 7)``; the heading is drawn as a line from the centre to
the front face.
"""
import os
import zlib
from typing import Optional
from typing import Sequence as Seq

import numpy as np

from ..geometry import bev_corners

CLASS_COLOURS = ('tab:blue', 'tab:orange', 'tab:green', 'tab:red', 'tab:purple')
#: track-id colours (a stable hash of the id picks one)
TRACK_COLOURS = ('crimson', 'darkorange', 'gold', 'limegreen', 'teal', 'deepskyblue', 'navy',
                 'darkviolet', 'magenta', 'saddlebrown', 'black', 'olive')


def plot_bev(path: str, points: np.ndarray, boxes: Optional[np.ndarray] = None,
             labels: Optional[np.ndarray] = None, class_names: Seq[str] = (),
             extent: float = 60.0, title: str = '', pred_boxes: Optional[np.ndarray] = None,
             max_points: int = 60000, seed: int = 0, pred_ids: Optional[Seq] = None) -> str:
    """Save a BEV PNG of ``points (N, ≥3)`` with GT ``boxes`` (solid) and ``pred_boxes``
    (dashed; black, or one colour per track id with ``pred_ids`` ``(M,)``), within ``±extent``
    metres of the origin; returns ``path``.

    Points are subsampled to ``max_points`` (seeded) and coloured by height.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    pts = np.asarray(points)
    near = (np.abs(pts[:, 0]) < extent) & (np.abs(pts[:, 1]) < extent)
    pts = pts[near]
    if pts.shape[0] > max_points:
        pts = pts[np.random.default_rng(seed).choice(pts.shape[0], max_points, replace=False)]
    ax.scatter(pts[:, 0], pts[:, 1], s=0.2, c=pts[:, 2], cmap='viridis', vmin=-2.5, vmax=3.0,
               linewidths=0)
    handles = {}
    for box_set, dashed in ((boxes, False), (pred_boxes, True)):
        if box_set is None or len(box_set) == 0:
            continue
        box_set = np.asarray(box_set, dtype=np.float64)
        corners = bev_corners(box_set)
        for i, c in enumerate(corners):
            if dashed and pred_ids is not None:
                colour = TRACK_COLOURS[zlib.crc32(str(pred_ids[i]).encode()) % len(
                    TRACK_COLOURS)]
                style, name = '--', 'prediction (colour: track id)'
            elif dashed:
                colour, style, name = 'black', '--', 'prediction'
            else:
                lab = int(labels[i]) if labels is not None else 0
                colour = CLASS_COLOURS[lab % len(CLASS_COLOURS)]
                style = '-'
                name = class_names[lab] if lab < len(class_names) else f'class {lab}'
            loop = np.vstack([c, c[:1]])
            line, = ax.plot(loop[:, 0], loop[:, 1], style, color=colour, lw=0.9)
            front = c[[0, 3]].mean(axis=0)
            ax.plot([box_set[i, 0], front[0]], [box_set[i, 1], front[1]], style, color=colour,
                    lw=0.9)
            handles.setdefault(name, line)
    if handles:
        ax.legend(handles.values(), handles.keys(), loc='upper right', fontsize=8)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect('equal')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
