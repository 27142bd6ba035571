"""The refine stage of auto-labelling: the refiner checkpoint over the track databases of many
sequences in mmengine's test loop (all ranks; the loop shards them), refined TrackSets (world
frame) written by :class:`~ctrl_plugin.evaluation.TrackRefineMetric`, each with its key file.
"""
import json
import os
import time
from typing import Dict, List

from ...structures import TrackSet
from ...utils.io import atomic_write
from .layout import RunLayout
from .records import StageSummary, counts_of, recorded_counts, up_to_date, write_key


def refined_path(settings, layout: RunLayout, name: str) -> str:
    """The refined TrackSet of ``name`` (the proposals when no refiner is configured)."""
    return layout.stage_file('refined' if settings.refiner is not None else 'proposals', name)


def refine(settings, seq_root: str, layout: RunLayout, names: List[str],
           keys: Dict[str, dict], resume: bool, launcher: str) -> StageSummary:
    """Refine the sequences of ``names`` not yet refined; returns the stage's summary."""
    summ = StageSummary('refine')
    ref = settings.refiner
    if ref is None:
        return summ
    from mmengine.dist import barrier, get_dist_info

    from ..runner import enable_tta, load_config, run_test_loop
    pending = [n for n in names if not (resume and up_to_date(
        refined_path(settings, layout, n), keys[n]['refine']))]
    summ.kept = len(names) - len(pending)
    if pending:
        start = time.perf_counter()
        manifest = layout.refiner_manifest()
        rank, world = get_dist_info()
        if rank == 0:
            entries = [dict(name=n, file=n + '.npz', tracks=recorded_counts(
                layout.stage_file('trackdata', n)).get('tracks', 0)) for n in pending]
            with atomic_write(manifest, 'w') as fh:
                json.dump(dict(split='autolabel', sequences=entries,
                               meta=dict(seq_root=os.path.abspath(seq_root))), fh, indent=1)
        if world > 1:
            barrier()
        cfg = load_config(ref.config, work_dir=layout.path('work'),
                          cfg_options=ref.cfg_options, launcher=launcher)
        cfg.test_dataloader.dataset.ann_file = manifest
        cfg.test_evaluator = dict(type='TrackRefineMetric', seq_root=seq_root,
                                  sequences=pending, write_only=True, with_mot=False,
                                  out_dir=layout.path('refined'))
        if ref.tta:
            enable_tta(cfg)
        run_test_loop(cfg, ref.checkpoint)
        summ.seconds = time.perf_counter() - start
        if rank == 0:
            for n in pending:
                path = refined_path(settings, layout, n)
                write_key(path, keys[n]['refine'], counts_of(TrackSet.load(path)))
        summ.run = len(pending)
    for n in names:
        counts = recorded_counts(refined_path(settings, layout, n))
        summ.tracks += counts.get('tracks', 0)
        summ.boxes += counts.get('boxes', 0)
    return summ
