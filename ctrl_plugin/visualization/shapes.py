"""Aggregated object shapes of tracks: every frame's points in its own box's coordinates,
stacked (the paper's TCO figure: sharper shapes after TCO). matplotlib, no display needed.

Coordinates: canonical box coordinates (origin at the box centre, x along the heading, z up),
metres. A well-placed track gives one crisp shape; misplaced boxes smear it.
"""
from typing import List, NamedTuple, Optional
from typing import Sequence as Seq

import numpy as np


class ShapePanel(NamedTuple):
    """One picture column: a title, the stacked ``(N, 3)`` points of a track and optionally
    the box size ``(l, w, h)`` to outline."""

    title: str
    points: np.ndarray
    size: Optional[np.ndarray] = None


def stack_shapes(crops: Seq[np.ndarray]) -> np.ndarray:
    """``(ΣN, 3)``: the per-frame crops (box coordinates) of one track stacked."""
    parts = [np.asarray(c, np.float64).reshape(-1, 3) for c in crops]
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def track_shape_panels(sequence, rows: List[List[tuple]], height_margin: float = 1.0
                       ) -> List[List[ShapePanel]]:
    """Panels of stacked shapes: ``rows`` of ``(title, Track)`` (world-frame tracks of
    ``sequence``); every panel's crops come from one pass over the point files (boxes grown by
    ``height_margin`` metres in height, as TCO crops), the outline is the median box size."""
    from ..postprocess.box_points import crop_track_points
    from ..structures import Track, TrackSet
    flat = []  # (row, title, track renamed to be unique in one TrackSet)
    for r, row in enumerate(rows):
        for title, t in row:
            flat.append((r, title, Track(f'{len(flat)}', t.label, t.frame_idx, t.boxes_world,
                                         t.scores, t.source, validate=False)))
    crops = crop_track_points(TrackSet(sequence.name, [f[2] for f in flat], len(sequence)),
                              sequence, height_margin=height_margin)
    out = [[] for _ in rows]
    for r, title, t in flat:
        out[r].append(ShapePanel(title, stack_shapes(crops[t.track_id].points),
                                 np.median(t.boxes_world[:, 3:6], axis=0)))
    return out


def plot_track_shapes(path: str, rows: List[List[ShapePanel]], title: str = '',
                      max_points: int = 20000, seed: int = 0) -> str:
    """Save a PNG: one row per track, one column per panel (e.g. before / after TCO), each a
    top view (x–y) over a side view (x–z) of the stacked points, with the panel's box outline
    when it has a size. Points are subsampled to ``max_points`` per panel (seeded). Returns
    ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    if not rows or not rows[0]:
        raise ValueError('plot_track_shapes: nothing to draw')
    cols = len(rows[0])
    fig, axes = plt.subplots(2 * len(rows), cols, figsize=(3.6 * cols, 3.0 * len(rows)),
                             dpi=110, squeeze=False)
    rng = np.random.default_rng(seed)
    for r, panels in enumerate(rows):
        for c, panel in enumerate(panels):
            pts = panel.points
            if len(pts) > max_points:
                pts = pts[rng.choice(len(pts), max_points, replace=False)]
            for k, (ax, dims) in enumerate(((axes[2 * r, c], (0, 1)), (axes[2 * r + 1, c],
                                                                       (0, 2)))):
                ax.scatter(pts[:, dims[0]], pts[:, dims[1]], s=0.3, c='k', alpha=0.4,
                           linewidths=0)
                if panel.size is not None:
                    half = np.asarray(panel.size, np.float64)[list(dims)] / 2
                    ax.plot([-half[0], half[0], half[0], -half[0], -half[0]],
                            [-half[1], -half[1], half[1], half[1], -half[1]], 'r-', lw=0.6)
                ax.set_aspect('equal')
                ax.tick_params(labelsize=6)
                if k == 0:
                    ax.set_title(f'{panel.title} ({len(panel.points)} pts)', fontsize=7)
                ax.set_xlabel('x (m)' if k else '', fontsize=6)
                ax.set_ylabel('y (m)' if k == 0 else 'z (m)', fontsize=6)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
