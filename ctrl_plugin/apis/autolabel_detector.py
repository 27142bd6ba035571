"""The detector sources of auto-labelling that serve all sequences at once:
``detector=dict(type='mmdet3d', config=..., checkpoint=...)`` — any mmdet3d LiDAR detector run
in mmengine's test loop over the sequences' frames — and ``detector=dict(type='results',
path=...)`` — the ``DumpResults`` pickle of such a run, read once.

For ``mmdet3d`` the detector config's ``test_dataloader.dataset`` becomes a
:class:`~ctrl_plugin.datasets.SequenceFrameDataset` over ``seq_root`` (its other keys —
pipeline, metainfo — are kept; the pipeline must pack ``sequence_name`` and ``frame_idx``, or
``lidar_path``, into the samples' metainfo, as ``configs/_base_/datasets/
sequence_frames_3class.py`` does) and its predictions are dumped by mmengine's
``DumpResults``. The results are grouped into one ``detections/<sequence>.npz`` per sequence
(ego-frame boxes ``(x, y, z_bottom, l, w, h, yaw)``), each with its key file — the
per-sequence detect stage then finds them up to date.
"""
import os
import time
from typing import Dict, List

from ..sequences import read_sequence
from .autolabel_records import StageSummary, recorded_counts, up_to_date, write_key


def run_detector(labeler, seq_root: str, out_dir: str, names: List[str],
                 keys: Dict[str, dict], resume: bool) -> StageSummary:
    """Detections of every sequence of ``names`` not yet up to date (all ranks run the
    detector; rank 0 writes the files); returns the stage's summary."""
    from mmengine.dist import barrier, get_dist_info

    from ..sequences.mmdet3d_results import detections_from_results
    from .config import load_config, retarget_dataset, run_test_loop, without_hooks
    det = labeler.settings['detector']
    summ = StageSummary('detector')
    folder = os.path.join(out_dir, 'detections')
    pending = [n for n in names if not (resume and up_to_date(
        os.path.join(folder, n + '.npz'), keys[n]['detect']))]
    summ.kept = len(names) - len(pending)
    if pending:
        start = time.perf_counter()
        rank, world = get_dist_info()
        if det['type'] == 'results':  # it may hold every sequence: group them all
            results, covered = det['path'], names
        else:
            covered = pending
            results = os.path.join(out_dir, 'work_detector', 'results.pkl')
            cfg = load_config(det['config'], work_dir=os.path.join(out_dir, 'work_detector'),
                              cfg_options=det.get('cfg_options') or None,
                              launcher=labeler.launcher)
            cfg.test_dataloader.dataset = retarget_dataset(
                cfg.test_dataloader.dataset, type='SequenceFrameDataset', data_root=seq_root,
                sequences=pending, test_mode=True, frame_interval=1)
            cfg.test_evaluator = dict(type='DumpResults', out_file_path=results)
            # the tracker is the next stage here, not a hook of the detector's test loop
            without_hooks(cfg, 'BidirectionalTrackingHook')
            run_test_loop(cfg, det['checkpoint'])
        if rank == 0:
            seqs = [read_sequence(os.path.join(seq_root, n)) for n in covered]
            os.makedirs(folder, exist_ok=True)
            for seq, dets in zip(seqs, detections_from_results(results, seqs)):
                if seq.name not in pending:
                    continue
                path = os.path.join(folder, seq.name + '.npz')
                dets.save(path)
                write_key(path, keys[seq.name]['detect'],
                          dict(tracks=0, boxes=sum(len(f) for f in dets.frames)))
        if world > 1:
            barrier()
        summ.run = len(pending)
        summ.seconds = time.perf_counter() - start
    summ.boxes = sum(recorded_counts(os.path.join(folder, n + '.npz')).get('boxes', 0)
                     for n in names)
    return summ
