"""The stages of auto-labelling after the refiner: post-processing and exports per sequence,
then the run-wide outputs (``infos.pkl``, ``waymo_pred.npz``, ``manifest.json``,
``errors.json``, the report). Paths: :class:`~.layout.RunLayout`; TrackSets world frame.
"""
import json
import os
import time
from typing import List, Optional

import mmengine

from ...sequences import read_sequence
from ...structures import DEFAULT_CLASSES, TrackSet
from ...utils.io import atomic_write
from . import export
from . import stages as stage_fns
from .layout import RunLayout
from .operating_point import apply_operating_point
from .records import counts_of, gather_outcomes, recorded_counts, tally, up_to_date, write_key
from .refine import refined_path


def finish_job(job) -> dict:
    """Post-process and export one sequence (this process, one thread); ``job = (seq_dir,
    refined file, layout, steps, keys, resume, strict, provenance, thresholds)``; returns
    ``{stage: (ran, seconds, counts)}`` or ``{'error': message}``."""
    import torch
    torch.set_num_threads(1)
    seq_dir, in_path, layout, steps, keys, resume, strict, provenance, thresholds = job
    out = {}
    try:
        seq = read_sequence(seq_dir)
        final = layout.stage_file('final', seq.name)
        ts = None
        if resume and up_to_date(final, keys['postprocess']):
            out['postprocess'] = (False, 0.0, recorded_counts(final))
        else:
            start = time.perf_counter()
            ts = stage_fns.postprocess(seq, TrackSet.load(in_path), steps)
            os.makedirs(os.path.dirname(final), exist_ok=True)
            ts.save(final)
            counts = counts_of(ts)
            write_key(final, keys['postprocess'], counts)
            out['postprocess'] = (True, time.perf_counter() - start, counts)
        samples = layout.det3d_samples(seq.name)
        if resume and up_to_date(samples, keys['export']):
            out['export'] = (False, 0.0, recorded_counts(samples))
        else:
            start = time.perf_counter()
            ts = apply_operating_point(ts or TrackSet.load(final), thresholds)
            write_exports(seq, ts, layout, provenance, proposal_lookup(layout, in_path,
                                                                       seq.name))
            counts = counts_of(ts)
            write_key(samples, keys['export'], counts)
            out['export'] = (True, time.perf_counter() - start, counts)
    except (ValueError, FileNotFoundError, OSError) as err:
        if strict:
            raise
        return dict(error=f'{type(err).__name__}: {err}')
    return out


def write_exports(seq, trackset: TrackSet, layout: RunLayout, provenance: dict,
                  lookup: Optional[dict]) -> None:
    """The per-sequence exports: the label sequence and the ``Det3DDataSample`` pickle."""
    export.write_label_sequence(seq, trackset, layout.path('labels'), provenance, lookup)
    samples = layout.det3d_samples(seq.name)
    os.makedirs(os.path.dirname(samples), exist_ok=True)
    export.write_det3d_samples(samples, seq, trackset, provenance, lookup)


def proposal_lookup(layout: RunLayout, refined: str, name: str) -> Optional[dict]:
    """The proposal scores of a refined sequence (None: no refiner, the labels' scores are
    the proposals')."""
    path = layout.stage_file('proposals', name)
    if os.path.abspath(refined) == os.path.abspath(path) or not os.path.isfile(path):
        return None
    return export.proposal_scores(TrackSet.load(path))


def finish_sequences(labeler, seq_root: str, layout: RunLayout, names: List[str], keys,
                     resume, strict, result) -> None:
    """Post-processing and exports of this rank's sequences; the outcomes of every rank go
    into ``result``."""
    from ...utils.processes import run_jobs
    prov = labeler.provenance()
    point = labeler.operating_point()
    thresholds = None if point is None else point['thresholds']
    jobs = [(os.path.join(seq_root, n), refined_path(labeler.settings, layout, n), layout,
             list(labeler.settings.postprocess), keys[n], resume, strict, prov, thresholds)
            for n in names]
    print(f'[autolabel] post-processing and exports of {len(jobs)} sequence(s)')
    outcomes = dict(zip(names, run_jobs(finish_job, jobs, labeler.workers)))
    tally(gather_outcomes(outcomes), ('postprocess', 'export'), result)


def choose_operating_point_here(labeler, seq_root: str, layout: RunLayout, seqs, finals,
                                props) -> Optional[dict]:
    """The run's operating point: the stored one; or, when ``export.operating_point`` names
    a file that does not exist yet and every sequence has GT, the best-MOTA cutoffs of these
    labels, written there — then this run's per-sequence exports are redone with it."""
    from .operating_point import choose_operating_point, write_operating_point
    path = labeler.settings.export.operating_point
    point = labeler.operating_point()
    if point is not None or not path or not seqs or not all(
            f.gt is not None for s in seqs for f in s.frames):
        return point
    point = choose_operating_point(seqs, finals, dict(
        seq_root=os.path.abspath(seq_root), out_dir=os.path.abspath(layout.root),
        sequences=[s.name for s in seqs]), classes=tuple(seqs[0].classes))
    write_operating_point(path, point)
    print(f'[autolabel] operating point chosen on {seq_root} (best MOTA): '
          f'{point["thresholds"]} -> {path}')
    labeler.file_keys.forget()  # the operating point file is new
    prov = labeler.provenance()
    for seq, final, lookup in zip(seqs, finals, props):
        ts = apply_operating_point(final, point['thresholds'])
        write_exports(seq, ts, layout, prov, lookup)
        write_key(layout.det3d_samples(seq.name),
                  labeler.stage_keys(os.path.join(seq_root, seq.name))['export'],
                  counts_of(ts))
    return point


def write_run_outputs(labeler, seq_root: str, layout: RunLayout, result, keys) -> str:
    """Rank 0: ``infos.pkl``, ``waymo_pred.npz``, ``manifest.json``, ``errors.json`` and the
    report; returns the report path."""
    from .report import write_report
    start = time.perf_counter()
    seqs = [read_sequence(os.path.join(seq_root, n)) for n in result.sequences]
    finals = [TrackSet.load(layout.stage_file('final', s.name)) for s in seqs]
    props = [proposal_lookup(layout, refined_path(labeler.settings, layout, s.name), s.name)
             for s in seqs]
    point = choose_operating_point_here(labeler, seq_root, layout, seqs, finals, props)
    thresholds = None if point is None else point['thresholds']
    infos = []
    for s in seqs:
        infos += mmengine.load(layout.label_sequence(s.name))['data_list']
    classes = seqs[0].classes if seqs else DEFAULT_CLASSES
    prov = labeler.provenance()
    export.write_infos_pkl(layout.infos, infos, classes, prov)
    if point is not None:  # the full, unthresholded set beside it
        every = []
        for s, f, p in zip(seqs, finals, props):
            every += export.label_infos(*export.label_sequence(s, f, provenance=prov,
                                                               proposals=p))
        export.write_infos_pkl(layout.infos_all, every, classes, prov)
    if seqs:
        export.write_waymo_npz(layout.waymo_pred, seqs,
                               [apply_operating_point(f, thresholds) for f in finals], prov,
                               props)
    with atomic_write(layout.errors, 'w') as fh:
        json.dump(result.errors, fh, indent=1)
    with atomic_write(layout.manifest, 'w') as fh:
        json.dump(dict(settings=labeler.settings.to_dict(), provenance=prov,
                       sequences=result.sequences, keys={n: keys[n] for n in result.sequences},
                       stages={k: vars(v) for k, v in result.stages.items()}), fh, indent=1,
                  default=str)
    path = write_report(labeler, seqs, layout, result)
    print(f'[autolabel] exports and report: {time.perf_counter() - start:.1f} s -> {path}')
    return path
