"""The per-sequence stages of auto-labelling as pure functions (no runner, no registry state).

Every function takes one :class:`~ctrl_plugin.structures.Sequence` (ego-frame points and
poses; GT optional) and what the stage before it produced, and returns this stage's output:

=============  =========================================================================
stage          output (world frame for tracks; LiDAR boxes ``(x, y, z_bottom, l, w, h,
               yaw)``)
=============  =========================================================================
detect         :class:`SequenceDetections` (ego frames; the detector source's)
track          :class:`TrackSet`
proposals      :class:`TrackSet` (rescored and/or smoothed tracks: the refiner's input)
trackdata      a track database file (see :mod:`ctrl_plugin.track_database`)
postprocess    :class:`TrackSet` (empty-box removal, TCO, … in order)
=============  =========================================================================

The detect stage is the detector source's (:mod:`.sources`); the refine stage runs the refiner
checkpoint in mmengine's test loop over many sequences at once (:mod:`.refine`), and so do
the batch detector sources (:mod:`.detector`). :func:`sequence_job` runs the per-sequence
stages of one sequence with the run's keyed resume (labelling and training alike).
"""
import os
import pickle
import time
from typing import List, Optional

from ...sequences import read_sequence
from ...structures import Sequence, SequenceDetections, TrackSet
from .records import counts_of, recorded_counts, up_to_date, write_key
from .settings import ProposalSettings

#: per-sequence stages in order, with their output folder
SEQUENCE_STAGES = (('detect', 'detections'), ('track', 'tracks'), ('proposals', 'proposals'),
                   ('trackdata', 'trackdata'))


def stage_list(settings) -> tuple:
    """The per-sequence stages a run needs (no track databases without a refiner)."""
    return SEQUENCE_STAGES if settings.refiner is not None else SEQUENCE_STAGES[:3]


def sequence_job(job) -> dict:
    """Run the per-sequence stages (detect → trackdata) of one sequence in this process;
    ``job = (seq_dir, layout, settings, keys, resume, strict)``; returns ``{stage: (ran,
    seconds, counts)}`` or ``{'error': message}``. An output whose key file matches is kept
    with ``resume`` (a batch source's detections always: it wrote them before)."""
    import torch
    torch.set_num_threads(1)
    seq_dir, layout, settings, keys, resume, strict = job
    out = {}
    todo = stage_list(settings)
    try:
        seq = read_sequence(seq_dir)
        prev = None
        for i, (name, folder) in enumerate(todo):
            path = layout.stage_file(folder, seq.name)
            ran_before = name == 'detect' and settings.detector.batch
            if (resume or ran_before) and up_to_date(path, keys[name]):
                out[name] = (False, 0.0, recorded_counts(path))
                prev = None  # read again only if a later stage runs
                continue
            if prev is None and i > 0:
                before = layout.stage_file(todo[i - 1][1], seq.name)
                prev = SequenceDetections.load(before) if i == 1 else TrackSet.load(before)
            start = time.perf_counter()
            prev = _run_stage(name, seq, prev, path, settings)
            counts = counts_of(prev)
            write_key(path, keys[name], counts)
            out[name] = (True, time.perf_counter() - start, counts)
    except (ValueError, FileNotFoundError, OSError) as err:
        if strict:
            raise
        return dict(error=f'{type(err).__name__}: {err}')
    return out


def _run_stage(name: str, seq, prev, path: str, settings):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if name == 'detect':
        out = settings.detector.detect(seq)
    elif name == 'track':
        out = track(seq, prev, settings.tracker)
    elif name == 'proposals':
        out = proposals(prev, settings.proposals)
    else:
        return build_track_data(seq, prev, path, settings.track_data)
    out.save(path)
    return out



def track(seq: Sequence, detections: SequenceDetections, cfg: dict) -> TrackSet:
    """Track ``detections`` with the tracker of config ``cfg`` (``TASK_UTILS``)."""
    from mmdet3d.registry import TASK_UTILS

    from ...tracking import track_sequence
    return track_sequence(detections, seq.timestamps, seq.poses, TASK_UTILS.build(dict(cfg)),
                          seq.name)


def proposals(trackset: TrackSet, cfg: Optional[ProposalSettings]) -> TrackSet:
    """The refiner's proposals: rescoring first (``cfg.rescorer``), then temporal smoothing
    (``cfg.smoothing_window``); neither: the tracks themselves. The rescorer file is a
    pickle written by ``tools/stage_tools/rescore_tracks.py`` or the training (load only files you
    wrote
    yourself)."""
    if cfg is None or not (cfg.rescorer or cfg.smoothing_window):
        return trackset
    from ...postprocess import smooth_trackset
    if cfg.rescorer:
        with open(cfg.rescorer, 'rb') as fh:
            trackset = pickle.load(fh).rescore(trackset)
    if cfg.smoothing_window:
        trackset = smooth_trackset(trackset, int(cfg.smoothing_window))
    return trackset


def build_track_data(seq: Sequence, trackset: TrackSet, out_path: str, options: dict) -> dict:
    """Write the track database of ``trackset`` to ``out_path``; returns its manifest entry.
    ``options``: ``extra_width``, ``max_points``, ``seed`` (as
    ``tools/dataset_converters/create_track_data.py``;
    GT is attached when every frame has it)."""
    from ...track_database import build_sequence_track_data, write_database
    kw = dict(options)
    kw.setdefault('with_gt', all(f.gt is not None for f in seq.frames))
    records, gt, meta, stats = build_sequence_track_data(seq, trackset, **kw)
    entry = dict(name=seq.name, file=os.path.basename(out_path), tracks=stats.tracks,
                 proposals=stats.proposals, points=stats.points)
    write_database(out_path, seq.name, records, gt, dict(meta, build_options=kw,
                                                         manifest_entry=entry))
    return entry


def postprocess(seq: Sequence, trackset: TrackSet, steps: List[dict]) -> TrackSet:
    """Run the post-processing steps (``TASK_UTILS`` configs, e.g. ``EmptyBoxRemover``,
    ``TrackCoherenceOptimizer``) in order."""
    from mmdet3d.registry import TASK_UTILS
    for cfg in steps or []:
        trackset = TASK_UTILS.build(dict(cfg))(trackset, seq)
    return trackset
