"""The batch detector stage of auto-labelling: a batch source (:mod:`.sources`: ``mmdet3d``,
``results``) runs once over many sequences and its ``DumpResults`` pickle is grouped into one
``detections/<sequence>.npz`` per sequence (ego-frame boxes ``(x, y, z_bottom, l, w, h,
yaw)``), each with its key file — the per-sequence detect stage then finds them up to date.
"""
import os
import time
from typing import Dict, List

from ...sequences import read_sequence
from .layout import RunLayout
from .records import StageSummary, recorded_counts, up_to_date, write_key


def run_batch_detector(source, seq_root: str, layout: RunLayout, names: List[str],
                       keys: Dict[str, dict], resume: bool, launcher: str) -> StageSummary:
    """Detections of every sequence of ``names`` not yet up to date (all ranks run the
    source; rank 0 writes the files); returns the stage's summary."""
    from mmengine.dist import barrier, get_dist_info

    from ...sequences.mmdet3d_results import detections_from_results
    summ = StageSummary('detector')
    pending = [n for n in names if not (resume and up_to_date(
        layout.stage_file('detections', n), keys[n]['detect']))]
    summ.kept = len(names) - len(pending)
    if pending:
        start = time.perf_counter()
        rank, world = get_dist_info()
        results, covered = source.dump_results(seq_root, pending,
                                               layout.path('work_detector'), launcher)
        covered = names if covered is None else covered
        if rank == 0:
            seqs = [read_sequence(os.path.join(seq_root, n)) for n in covered]
            os.makedirs(layout.path('detections'), exist_ok=True)
            for seq, dets in zip(seqs, detections_from_results(results, seqs)):
                if seq.name not in pending:
                    continue
                path = layout.stage_file('detections', seq.name)
                dets.save(path)
                write_key(path, keys[seq.name]['detect'],
                          dict(tracks=0, boxes=sum(len(f) for f in dets.frames)))
        if world > 1:
            barrier()
        summ.run = len(pending)
        summ.seconds = time.perf_counter() - start
    summ.boxes = sum(recorded_counts(layout.stage_file('detections', n)).get('boxes', 0)
                     for n in names)
    return summ
