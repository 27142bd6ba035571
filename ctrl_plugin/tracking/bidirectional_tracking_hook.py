"""mmengine hook: track a base detector's predictions right after its test/val loop."""
import os
from collections import defaultdict
from typing import Dict, Optional
from typing import Sequence as Seq

import numpy as np
from mmdet3d.registry import HOOKS, TASK_UTILS
from mmengine.dist import all_gather_object, get_rank
from mmengine.hooks import Hook
from mmengine.logging import print_log

from ..structures import FrameDetections
from ..utils.arrays import to_numpy
from .bidirectional_immortal_tracker import track_sequence


@HOOKS.register_module()
class BidirectionalTrackingHook(Hook):
    """Group a test (or val) loop's predictions by sequence, track them, write TrackSets.

    Add to a base-detector config whose dataset provides ``sequence_name``, ``frame_idx``,
    ``timestamp`` and ``ego2global`` in the samples' metainfo (e.g.
    :class:`~ctrl_plugin.datasets.SequenceFrameDataset` with those ``meta_keys``)::

        custom_hooks = [dict(type='BidirectionalTrackingHook')]

    After the loop, every rank's predictions are gathered, rank 0 runs the tracker per
    sequence and writes ``<work_dir>/<out_dir>/<sequence>.npz``
    (:class:`~ctrl_plugin.structures.TrackSet`, world frame).

    Args:
        tracker: config dict of the tracker (``TASK_UTILS``); default settings if None.
        out_dir: sub-directory of the work dir for the TrackSets.
        loop: ``'test'`` or ``'val'``: which loop's predictions to track.
    """

    priority = 'LOW'

    def __init__(self, *, tracker: Optional[dict] = None, out_dir: str = 'tracks',
                 loop: str = 'test') -> None:
        if loop not in ('test', 'val'):
            raise ValueError(f"loop must be 'test' or 'val', got {loop!r}")
        self.tracker_cfg = dict(tracker or dict(type='BidirectionalImmortalTracker'))
        self.out_dir = out_dir
        self.loop = loop
        self._frames: Dict[str, dict] = defaultdict(dict)

    # collection ---------------------------------------------------------------------------
    def _collect(self, outputs: Seq) -> None:
        for sample in outputs or []:
            meta = sample.metainfo
            missing = [k for k in ('sequence_name', 'frame_idx', 'timestamp', 'ego2global')
                       if k not in meta]
            if missing:
                raise KeyError(f'BidirectionalTrackingHook: sample metainfo lacks {missing}; '
                               'add them to Pack3DDetInputs.meta_keys')
            pred = sample.pred_instances_3d
            boxes = to_numpy(pred.bboxes_3d)
            self._frames[str(meta['sequence_name'])][int(meta['frame_idx'])] = (
                boxes.reshape(len(boxes), -1)[:, :7] if len(boxes) else np.zeros((0, 7)),
                to_numpy(pred.scores_3d), to_numpy(pred.labels_3d), float(meta['timestamp']),
                np.asarray(meta['ego2global'], np.float64))

    def before_test_epoch(self, runner) -> None:
        """Start a fresh collection."""
        self._frames = defaultdict(dict)

    before_val_epoch = before_test_epoch

    def after_test_iter(self, runner, batch_idx: int, data_batch=None, outputs=None) -> None:
        """Keep this batch's predictions."""
        if self.loop == 'test':
            self._collect(outputs)

    def after_val_iter(self, runner, batch_idx: int, data_batch=None, outputs=None) -> None:
        """Keep this batch's predictions (``loop='val'``)."""
        if self.loop == 'val':
            self._collect(outputs)

    # tracking -----------------------------------------------------------------------------
    def after_test_epoch(self, runner, metrics=None) -> None:
        """Gather, track and write (rank 0)."""
        if self.loop == 'test':
            self.track_all(runner.work_dir)

    def after_val_epoch(self, runner, metrics=None) -> None:
        """Gather, track and write (rank 0; ``loop='val'``)."""
        if self.loop == 'val':
            self.track_all(runner.work_dir)

    def track_all(self, work_dir: str) -> Dict[str, str]:
        """Track every collected sequence; returns ``{sequence: written path}`` on rank 0."""
        merged: Dict[str, dict] = defaultdict(dict)
        for part in all_gather_object(dict(self._frames)):
            for name, frames in part.items():
                merged[name].update(frames)
        written = {}
        if get_rank() != 0:
            return written
        out = os.path.join(work_dir, self.out_dir)
        os.makedirs(out, exist_ok=True)
        for name in sorted(merged):
            frames = merged[name]
            n = max(frames) + 1
            lost = sorted(set(range(n)) - set(frames))
            if lost:
                raise ValueError(f'BidirectionalTrackingHook: sequence {name!r} has no '
                                 f'prediction for frame(s) {lost[:10]}; every frame is needed')
            dets = [FrameDetections(*frames[f][:3], field=f'{name} frame {f}')
                    for f in range(n)]
            tracker = TASK_UTILS.build(self.tracker_cfg)
            ts = track_sequence(dets, [frames[f][3] for f in range(n)],
                                [frames[f][4] for f in range(n)], tracker, name)
            path = os.path.join(out, f'{name}.npz')
            ts.save(path)
            written[name] = path
        print_log(f'BidirectionalTrackingHook: wrote {len(written)} TrackSet(s) to {out}',
                  logger='current')
        return written
