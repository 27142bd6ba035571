"""``detector=dict(type='mmdet3d', config=..., checkpoint=..., cfg_options=...)``: any mmdet3d
LiDAR detector, run in mmengine's test loop over the sequences' frames.

The detector config's ``test_dataloader.dataset`` becomes a
:class:`~ctrl_plugin.datasets.SequenceFrameDataset` over the sequences (its other keys —
pipeline, metainfo — are kept; the pipeline must pack ``sequence_name`` and ``frame_idx``, or
``lidar_path``, into the samples' metainfo, as ``configs/_base_/datasets/
sequence_frames_3class.py`` does); the predictions are dumped by mmengine's ``DumpResults``.
A missing checkpoint is trained on ``train_root`` (:mod:`..training`).
"""
import os
from typing import List, Tuple

from .base import DetectorSource, FileKeys, check_keys
from .registry import DETECTOR_SOURCES


@DETECTOR_SOURCES.register_module(name='mmdet3d')
class Mmdet3dSource(DetectorSource):
    """An mmdet3d detector: config + checkpoint.

    Args:
        config: the detector's config file.
        checkpoint: its checkpoint (the file to load, or to write when training with
            ``train_root``).
        cfg_options: overrides of the detector config (dict, as ``--cfg-options``).
    """

    name = 'mmdet3d'
    batch = True

    def __init__(self, **cfg) -> None:
        super().__init__(**cfg)
        check_keys(self, ('config', 'checkpoint', 'cfg_options'))
        self.config, self.checkpoint = cfg.get('config'), cfg.get('checkpoint')
        self.cfg_options = dict(cfg.get('cfg_options') or {})
        if not self.config or not os.path.isfile(self.config):
            raise ValueError(f'detector.config: no file {self.config!r}')
        if not self.checkpoint:
            raise ValueError('detector.checkpoint: required (the file to load, or to write '
                             'when training with train_root)')

    def key(self, seq_dir: str, file_keys: FileKeys) -> dict:
        """See :meth:`.base.DetectorSource.key`."""
        return dict(self.to_dict(), bytes=file_keys(self.config, self.checkpoint))

    def dump_results(self, seq_root: str, pending: List[str], work_dir: str,
                     launcher: str) -> Tuple[str, List[str]]:
        """See :meth:`.base.DetectorSource.dump_results`."""
        from ...runner import load_config, retarget_dataset, run_test_loop, without_hooks
        results = os.path.join(work_dir, 'results.pkl')
        cfg = load_config(self.config, work_dir=work_dir, cfg_options=self.cfg_options or None,
                          launcher=launcher)
        cfg.test_dataloader.dataset = retarget_dataset(
            cfg.test_dataloader.dataset, type='SequenceFrameDataset', data_root=seq_root,
            sequences=pending, test_mode=True, frame_interval=1)
        cfg.test_evaluator = dict(type='DumpResults', out_file_path=results)
        # the tracker is the next stage here, not a hook of the detector's test loop
        without_hooks(cfg, 'BidirectionalTrackingHook')
        run_test_loop(cfg, self.checkpoint)
        return results, pending

    def provenance(self, file_keys: FileKeys) -> dict:
        """See :meth:`.base.DetectorSource.provenance`."""
        return dict(super().provenance(file_keys),
                    content_key=file_keys(self.config, self.checkpoint))
