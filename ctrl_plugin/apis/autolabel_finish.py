"""The stages of :class:`~.autolabeler.AutoLabeler` after the per-sequence ones: the refiner
in mmengine's test loop, post-processing and exports per sequence, and the run-wide outputs
(``infos.pkl``, ``waymo_pred.npz``, ``manifest.json``, ``errors.json``, the report).

Paths and keys as in :mod:`.autolabeler`; TrackSets are world frame.
"""
import json
import os
import time
from typing import Dict, List, Optional

import mmengine

from ..sequences import read_sequence
from ..structures import DEFAULT_CLASSES, TrackSet
from ..utils.io import atomic_write
from . import autolabel_stages as stages
from . import exports
from .autolabel_records import (
    StageSummary,
    counts_of,
    gather_outcomes,
    recorded_counts,
    tally,
    up_to_date,
    write_key,
)
from .operating_point import apply_operating_point


def refined_path(labeler, out_dir: str, name: str) -> str:
    """The refined TrackSet of ``name`` (the proposals when no refiner is configured)."""
    folder = 'refined' if labeler.settings['refiner'] is not None else 'proposals'
    return os.path.join(out_dir, folder, name + '.npz')


def refine(labeler, seq_root: str, out_dir: str, names: List[str], keys: Dict[str, dict],
           resume: bool) -> StageSummary:
    """Run the refiner checkpoint over the track databases of the sequences not yet refined
    (all ranks: mmengine's test loop shards them); returns the stage's summary."""
    summ = StageSummary('refine')
    ref = labeler.settings['refiner']
    if ref is None:
        return summ
    from mmengine.dist import barrier, get_dist_info

    from .config import enable_tta, load_config, run_test_loop
    folder = os.path.join(out_dir, 'refined')
    pending = [n for n in names if not (resume and up_to_date(
        refined_path(labeler, out_dir, n), keys[n]['refine']))]
    summ.kept = len(names) - len(pending)
    if pending:
        start = time.perf_counter()
        manifest = os.path.join(out_dir, 'trackdata', 'autolabel_manifest.json')
        rank, world = get_dist_info()
        if rank == 0:
            entries = [dict(name=n, file=n + '.npz', tracks=recorded_counts(os.path.join(
                out_dir, 'trackdata', n + '.npz')).get('tracks', 0)) for n in pending]
            with atomic_write(manifest, 'w') as fh:
                json.dump(dict(split='autolabel', sequences=entries,
                               meta=dict(seq_root=os.path.abspath(seq_root))), fh, indent=1)
        if world > 1:
            barrier()
        cfg = load_config(ref['config'], work_dir=os.path.join(out_dir, 'work'),
                          cfg_options=ref.get('cfg_options'), launcher=labeler.launcher)
        cfg.test_dataloader.dataset.ann_file = manifest
        cfg.test_evaluator = dict(type='TrackRefineMetric', seq_root=seq_root,
                                  sequences=pending, write_only=True, with_mot=False,
                                  out_dir=folder)
        if ref.get('tta'):
            enable_tta(cfg)
        run_test_loop(cfg, ref['checkpoint'])
        summ.seconds = time.perf_counter() - start
        if rank == 0:
            for n in pending:
                path = refined_path(labeler, out_dir, n)
                write_key(path, keys[n]['refine'], counts_of(TrackSet.load(path)))
        summ.run = len(pending)
    for n in names:
        counts = recorded_counts(refined_path(labeler, out_dir, n))
        summ.tracks += counts.get('tracks', 0)
        summ.boxes += counts.get('boxes', 0)
    return summ


def finish_job(job) -> dict:
    """Post-process and export one sequence (this process, one thread); returns
    ``{stage: (ran, seconds, counts)}`` or ``{'error': message}``."""
    import torch
    torch.set_num_threads(1)
    seq_dir, in_path, out_dir, steps, keys, resume, strict, provenance, thresholds = job
    out = {}
    try:
        seq = read_sequence(seq_dir)
        final = os.path.join(out_dir, 'final', seq.name + '.npz')
        ts = None
        if resume and up_to_date(final, keys['postprocess']):
            out['postprocess'] = (False, 0.0, recorded_counts(final))
        else:
            start = time.perf_counter()
            ts = stages.postprocess(seq, TrackSet.load(in_path), steps)
            os.makedirs(os.path.dirname(final), exist_ok=True)
            ts.save(final)
            counts = counts_of(ts)
            write_key(final, keys['postprocess'], counts)
            out['postprocess'] = (True, time.perf_counter() - start, counts)
        samples = os.path.join(out_dir, 'det3d_samples', seq.name + '.pkl')
        if resume and up_to_date(samples, keys['export']):
            out['export'] = (False, 0.0, recorded_counts(samples))
        else:
            start = time.perf_counter()
            ts = apply_operating_point(ts or TrackSet.load(final), thresholds)
            props = _proposals(out_dir, in_path, seq.name)
            exports.write_label_sequence(seq, ts, os.path.join(out_dir, 'labels'), provenance,
                                         props)
            os.makedirs(os.path.dirname(samples), exist_ok=True)
            exports.write_det3d_samples(samples, seq, ts, provenance, props)
            counts = counts_of(ts)
            write_key(samples, keys['export'], counts)
            out['export'] = (True, time.perf_counter() - start, counts)
    except (ValueError, FileNotFoundError, OSError) as err:
        if strict:
            raise
        return dict(error=f'{type(err).__name__}: {err}')
    return out


def _proposals(out_dir: str, refined: str, name: str) -> Optional[dict]:
    """The proposal scores of a refined sequence (None: no refiner, the labels' scores are
    the proposals')."""
    path = os.path.join(out_dir, 'proposals', name + '.npz')
    if os.path.abspath(refined) == os.path.abspath(path) or not os.path.isfile(path):
        return None
    return exports.proposal_scores(TrackSet.load(path))


def finish_sequences(labeler, seq_root: str, out_dir: str, names: List[str], keys, resume,
                     strict, result) -> None:
    """Post-processing and exports of this rank's sequences; the outcomes of every rank go
    into ``result``."""
    from ..utils.processes import run_jobs
    prov = labeler.provenance()
    point = labeler.operating_point()
    thresholds = None if point is None else point['thresholds']
    jobs = [(os.path.join(seq_root, n), refined_path(labeler, out_dir, n), out_dir,
             labeler.settings['postprocess'], keys[n], resume, strict, prov, thresholds)
            for n in names]
    print(f'[autolabel] post-processing and exports of {len(jobs)} sequence(s)')
    outcomes = dict(zip(names, run_jobs(finish_job, jobs, labeler.workers)))
    tally(gather_outcomes(outcomes), ('postprocess', 'export'), result)


def choose_operating_point_here(labeler, seq_root: str, out_dir: str, seqs, finals,
                                props) -> Optional[dict]:
    """The run's operating point: the stored one; or, when ``export.operating_point`` names
    a file that does not exist yet and every sequence has GT, the best-MOTA cutoffs of these
    labels, written there — then this run's per-sequence exports are redone with it."""
    from .operating_point import choose_operating_point, write_operating_point
    path = labeler.settings['export'].get('operating_point')
    point = labeler.operating_point()
    if point is not None or not path or not seqs or not all(
            f.gt is not None for s in seqs for f in s.frames):
        return point
    point = choose_operating_point(seqs, finals, dict(
        seq_root=os.path.abspath(seq_root), out_dir=os.path.abspath(out_dir),
        sequences=[s.name for s in seqs]), classes=tuple(seqs[0].classes))
    write_operating_point(path, point)
    print(f'[autolabel] operating point chosen on {seq_root} (best MOTA): '
          f'{point["thresholds"]} -> {path}')
    labeler.__dict__.pop('_file_key_cache', None)  # the operating point file is new
    prov = labeler.provenance()
    for seq, final, lookup in zip(seqs, finals, props):
        ts = apply_operating_point(final, point['thresholds'])
        exports.write_label_sequence(seq, ts, os.path.join(out_dir, 'labels'), prov, lookup)
        samples = os.path.join(out_dir, 'det3d_samples', seq.name + '.pkl')
        exports.write_det3d_samples(samples, seq, ts, prov, lookup)
        write_key(samples, labeler.stage_keys(os.path.join(seq_root, seq.name))['export'],
                  counts_of(ts))
    return point


def write_run_outputs(labeler, seq_root: str, out_dir: str, result, keys) -> str:
    """Rank 0: ``infos.pkl``, ``waymo_pred.npz``, ``manifest.json``, ``errors.json`` and the
    report; returns the report path."""
    from .autolabel_report import write_report
    start = time.perf_counter()
    seqs = [read_sequence(os.path.join(seq_root, n)) for n in result.sequences]
    finals = [TrackSet.load(os.path.join(out_dir, 'final', s.name + '.npz')) for s in seqs]
    props = [_proposals(out_dir, refined_path(labeler, out_dir, s.name), s.name) for s in seqs]
    point = choose_operating_point_here(labeler, seq_root, out_dir, seqs, finals, props)
    thresholds = None if point is None else point['thresholds']
    infos = []
    for s in seqs:
        infos += mmengine.load(os.path.join(out_dir, 'labels', s.name, 'sequence.pkl'))[
            'data_list']
    classes = seqs[0].classes if seqs else DEFAULT_CLASSES
    prov = labeler.provenance()
    exports.write_infos_pkl(os.path.join(out_dir, 'infos.pkl'), infos, classes, prov)
    if point is not None:  # the full, unthresholded set beside it
        every = []
        for s, f, p in zip(seqs, finals, props):
            every += exports.label_infos(*exports.label_sequence(s, f, provenance=prov,
                                                                 proposals=p))
        exports.write_infos_pkl(os.path.join(out_dir, 'infos_all.pkl'), every, classes, prov)
    if seqs:
        exports.write_waymo_npz(
            os.path.join(out_dir, 'waymo_pred.npz'), seqs,
            [apply_operating_point(f, thresholds) for f in finals], prov, props)
    with atomic_write(os.path.join(out_dir, 'errors.json'), 'w') as fh:
        json.dump(result.errors, fh, indent=1)
    with atomic_write(os.path.join(out_dir, 'manifest.json'), 'w') as fh:
        json.dump(dict(settings=labeler.settings, provenance=prov, sequences=result.sequences,
                       keys={n: keys[n] for n in result.sequences},
                       stages={k: vars(v) for k, v in result.stages.items()}), fh, indent=1,
                  default=str)
    path = write_report(labeler, seqs, out_dir, result)
    print(f'[autolabel] exports and report: {time.perf_counter() - start:.1f} s -> {path}')
    return path
