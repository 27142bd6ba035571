"""The ``detector=dict(type='mmdet3d', config=..., checkpoint=...)`` stage of auto-labelling:
any mmdet3d LiDAR detector run in mmengine's test loop over the sequences' frames.

The detector config's ``test_dataloader.dataset`` becomes a
:class:`~ctrl_plugin.datasets.SequenceFrameDataset` over ``seq_root`` (its other keys —
pipeline, metainfo — are kept; the pipeline must pack ``sequence_name`` and ``frame_idx``, or
``lidar_path``, into the samples' metainfo, as ``configs/_base_/datasets/
sequence_frames_3class.py`` does); the predictions are dumped by mmengine's ``DumpResults``
and grouped into one ``detections/<sequence>.npz`` per sequence (ego-frame boxes
``(x, y, z_bottom, l, w, h, yaw)``), each with its key file — the per-sequence detect stage
then finds them up to date.
"""
import os
import time
from typing import Dict, List

from ..data import read_sequence
from ..structures import SequenceDetections


def run_detector(labeler, seq_root: str, out_dir: str, names: List[str],
                 keys: Dict[str, dict], resume: bool):
    """Detect every sequence of ``names`` whose detections are not up to date (all ranks;
    rank 0 writes the files); returns the stage's summary."""
    from mmengine.dist import barrier, get_dist_info
    from mmengine.runner import Runner

    from ..detection import detections_from_results
    from .autolabeler import StageSummary, up_to_date, write_key
    from .config import load_config
    det = labeler.settings['detector']
    summ = StageSummary('detector')
    folder = os.path.join(out_dir, 'detections')
    pending = [n for n in names if not (resume and up_to_date(
        os.path.join(folder, n + '.npz'), keys[n]['detect']))]
    summ.kept = len(names) - len(pending)
    if not pending:
        return summ
    start = time.perf_counter()
    rank, world = get_dist_info()
    dump = os.path.join(out_dir, 'work_detector', 'results.pkl')
    cfg = load_config(det['config'], work_dir=os.path.join(out_dir, 'work_detector'),
                      cfg_options=det.get('cfg_options') or None, launcher=labeler.launcher)
    ds = dict(cfg.test_dataloader.dataset)
    ds.update(type='SequenceFrameDataset', data_root=seq_root, sequences=pending,
              test_mode=True)
    for key in ('ann_file', 'data_prefix'):
        ds.pop(key, None)
    cfg.test_dataloader.dataset = ds
    cfg.test_evaluator = dict(type='DumpResults', out_file_path=dump)
    for key in ('train_dataloader', 'train_cfg', 'optim_wrapper', 'param_scheduler',
                'val_dataloader', 'val_cfg', 'val_evaluator'):  # only the test loop runs
        cfg[key] = None
    cfg.load_from = None
    runner = Runner.from_cfg(cfg)
    runner.load_checkpoint(det['checkpoint'], strict=True)
    runner.test()
    if rank == 0:
        seqs = [read_sequence(os.path.join(seq_root, n)) for n in pending]
        os.makedirs(folder, exist_ok=True)
        for seq, dets in zip(seqs, detections_from_results(dump, seqs)):
            path = os.path.join(folder, seq.name + '.npz')
            dets.save(path)
            write_key(path, keys[seq.name]['detect'], counts=dict(
                tracks=0, boxes=sum(len(f) for f in dets.frames)))
    if world > 1:
        barrier()
    summ.run = len(pending)
    summ.seconds = time.perf_counter() - start
    for n in names:
        path = os.path.join(folder, n + '.npz')
        if os.path.isfile(path):
            summ.boxes += sum(len(f) for f in SequenceDetections.load(path).frames)
    return summ
