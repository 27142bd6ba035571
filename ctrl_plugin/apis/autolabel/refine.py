"""The refine stage of auto-labelling: the refiner checkpoint over the track databases of many
sequences in mmengine's test loop (all ranks; the loop shards them), refined TrackSets (world
frame) written by :class:`~ctrl_plugin.evaluation.TrackRefineMetric`, each with its key file.
With ``refiner.classes`` set, the tracks of the other classes are then put back as they were
in the proposals (:func:`keep_proposals_outside`).
"""
import json
import os
import time
from typing import AbstractSet, Dict, List

from ...structures import DEFAULT_CLASSES, TrackSet
from ...utils.io import atomic_write
from .layout import RunLayout
from .records import StageSummary, counts_of, recorded_counts, up_to_date, write_key


def refined_path(settings, layout: RunLayout, name: str) -> str:
    """The refined TrackSet of ``name`` (the proposals when no refiner is configured)."""
    return layout.stage_file('refined' if settings.refiner is not None else 'proposals', name)


def keep_proposals_outside(refined: TrackSet, proposals: TrackSet, labels: AbstractSet[int],
                           where: str = '') -> TrackSet:
    """``refined`` with every track whose label is not in ``labels`` replaced by the track of
    the same ``track_id`` in ``proposals`` (world-frame boxes, scores and sources as the
    refiner's input had them). The two must hold the same track ids with the same labels (the
    refiner keeps both); otherwise a ValueError names ``where``."""
    by_id = {t.track_id: t for t in proposals.tracks}
    ref_ids = [t.track_id for t in refined.tracks]
    if set(ref_ids) != set(by_id) or len(ref_ids) != len(by_id):
        raise ValueError(f'{where}: the refined tracks ({len(ref_ids)}) are not the proposals\' '
                         f'({len(by_id)}): the refiner must keep every track id')
    tracks = []
    for t in refined.tracks:
        if by_id[t.track_id].label != t.label:
            raise ValueError(f'{where}: track {t.track_id!r} has label {t.label} refined and '
                             f'{by_id[t.track_id].label} in the proposals')
        tracks.append(t if t.label in labels else by_id[t.track_id])
    return TrackSet(refined.sequence_name, tracks, refined.num_frames, dict(refined.metainfo))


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
            labels = None if ref.classes is None else {
                DEFAULT_CLASSES.index(c) for c in ref.classes}
            for n in pending:
                path = refined_path(settings, layout, n)
                refined = TrackSet.load(path)
                if labels is not None:
                    refined = keep_proposals_outside(
                        refined, TrackSet.load(layout.stage_file('proposals', n)), labels,
                        where=path)
                    refined.save(path)
                write_key(path, keys[n]['refine'], counts_of(refined))
        summ.run = len(pending)
    for n in names:
        counts = recorded_counts(refined_path(settings, layout, n))
        summ.tracks += counts.get('tracks', 0)
        summ.boxes += counts.get('boxes', 0)
    return summ
