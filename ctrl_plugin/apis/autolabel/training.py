"""Training the models an auto-labelling config names but that do not exist yet
(``AutoLabeler(cfg, train_root=DIR)``, ``tools/autolabel.py --train-root DIR``), on labelled
sequences (GT boxes in every frame), in the order labelling needs them:

1. **detector** (``detector.type='mmdet3d'`` whose ``checkpoint`` file is missing): the
   detector config trained in mmengine's train loop on the frames of ``train_root``
   (``train_dataloader.dataset`` becomes a ``SequenceFrameDataset`` over those sequences; no
   validation); its last checkpoint is copied to ``detector.checkpoint``;
2. the training sequences' **detections and tracks** with the config's detector and tracker
   (the per-sequence stages and keys of labelling, so a resumed training keeps them);
3. **rescorer** (``proposals.rescorer`` missing): fitted on every training track with its GT
   label (:func:`~ctrl_plugin.postprocess.track_labels`, 3D IoU 0.3);
4. **refiner** (``refiner.checkpoint`` missing): its training proposals are the tracks
   rescored by 2-fold cross-fitting (:func:`~ctrl_plugin.postprocess.crossfit_rescore`: no
   track scored by a model that saw it; skipped without a rescorer) and smoothed as
   ``proposals.smoothing_window`` says; their track databases (``track_data`` options, with
   GT); the refiner config trained in mmengine's train loop on them (no validation); its
   last checkpoint is copied to ``refiner.checkpoint``.

A model file that exists is never retrained (delete it to train again); next to each trained
one ``<file>.trained_on.json`` records the training sequences, seconds and the settings it was
trained from (:func:`model_inputs`); :func:`stale_models` names the existing models whose
record differs from the current settings (the labeler prints them as warnings). Work files go
under the run's ``training/`` (:meth:`~.layout.RunLayout.training`): ``detections/``,
``tracks/``, ``train_proposals/``, ``trackdata/`` (with ``manifest.json``) and the mmengine
work dirs ``work_detector_train/``, ``work_refiner_train/`` (logs, epoch checkpoints;
``resume=True`` continues an interrupted training from the last one).
Frames: detections ego frame, tracks world frame, boxes ``(x, y, z_bottom, l, w, h, yaw)``.
"""
import json
import os
import pickle
import shutil
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Dict, List, Tuple

from ...sequences import list_sequences, read_sequence
from ...structures import TrackSet
from ...utils.io import atomic_write
from . import stages
from .layout import RunLayout
from .records import StageSummary, file_key, gather_outcomes, tally, up_to_date
from .settings import ProposalSettings


@dataclass
class TrainingResult:
    """What :func:`train_missing_models` did: one summary per model trained (``train
    <model>``) and per training-data stage (``train detect``, ``train track``, …), and the
    training sequences that failed (``{name: message}``)."""

    stages: Dict[str, StageSummary] = field(default_factory=dict)
    errors: Dict[str, str] = field(default_factory=dict)


def model_paths(settings) -> Dict[str, str]:
    """``{field: path}`` of every trainable model file the settings name (the detector only
    when its source is a trainable model)."""
    out = {}
    if settings.detector.checkpoint is not None:
        out['detector.checkpoint'] = settings.detector.checkpoint
    if settings.proposals.rescorer:
        out['proposals.rescorer'] = settings.proposals.rescorer
    if settings.refiner is not None:
        out['refiner.checkpoint'] = settings.refiner.checkpoint
    return out


def missing_models(settings) -> List[Tuple[str, str]]:
    """``(field, path)`` of every model file the settings name that does not exist."""
    return [(f, p) for f, p in model_paths(settings).items() if not os.path.isfile(p)]


def model_inputs(settings, key_of: Callable[[str], str] = file_key) -> Dict[str, dict]:
    """What each trainable model is made from, by field (JSON-able): the detector its config
    and options; the rescorer the detector (with its checkpoint's bytes, ``key_of(path)``: a
    labeler passes its cached file keys) and the tracker; the refiner those, the proposal
    recipe, the track-data options and its own config. Recorded in
    ``<file>.trained_on.json`` when a model is trained."""
    det = settings.detector
    det_in = {k: v for k, v in det.to_dict().items() if k != 'checkpoint'}
    tracks_in = dict(detector=det_in, tracker=settings.tracker, detector_bytes=(
        key_of(det.checkpoint) if det.checkpoint is not None else ''))
    out = {'detector.checkpoint': dict(detector=det_in), 'proposals.rescorer': tracks_in}
    ref, prop = settings.refiner, settings.proposals
    if ref is not None:
        out['refiner.checkpoint'] = dict(
            tracks_in, rescored=bool(prop.rescorer),
            smoothing_window=prop.smoothing_window, track_data=settings.track_data,
            refiner={k: v for k, v in ref.to_dict().items() if k not in ('checkpoint', 'tta')})
    return _plain(out)


def stale_models(settings, key_of: Callable[[str], str] = file_key) -> List[str]:
    """One message per existing model file whose ``.trained_on.json`` records other inputs
    (:func:`model_inputs`) than ``settings`` give — e.g. a rescorer fitted on the tracks of
    another tracker setting, or a refiner trained before the detector was retrained. Models
    without a record (trained elsewhere) are not judged."""
    inputs = model_inputs(settings, key_of)
    out = []
    for fld, path in model_paths(settings).items():
        if not os.path.isfile(path):
            continue
        now = inputs[fld]
        try:
            with open(path + '.trained_on.json') as fh:
                then = json.load(fh).get('inputs')
        except (OSError, ValueError):
            continue
        if then is None or then == now:
            continue
        differ = sorted(k for k in set(now) | set(then) if now.get(k) != then.get(k))
        out.append(f'{fld} {path}: trained from other {", ".join(differ)} than this config '
                   f'gives (see {path}.trained_on.json); delete it and give --train-root to '
                   'train it again')
    return out


def _plain(obj):
    """``obj`` as JSON would give it back (tuples → lists), for comparing with a record."""
    return json.loads(json.dumps(obj, sort_keys=True, default=str))


def train_missing_models(labeler, train_root: str, layout: RunLayout, *,
                         resume: bool = False, strict: bool = False) -> TrainingResult:
    """Train every missing model of ``labeler``'s settings on ``train_root`` (module doc);
    work files under ``layout``."""
    from mmengine.dist import barrier, get_dist_info
    missing = dict(missing_models(labeler.settings))
    result = TrainingResult()
    if not missing:
        return result
    names = _labelled_sequences(train_root, result, strict)
    rank, world = get_dist_info()
    s = labeler.settings
    if 'detector.checkpoint' in missing:
        det = s.detector
        result.stages['train detector'] = _train_runner(
            'detector', labeler, dict(config=det.config, checkpoint=det.checkpoint,
                                      cfg_options=det.cfg_options),
            layout.path('work_detector_train'), resume,
            dict(type='SequenceFrameDataset', data_root=train_root, sequences=names),
            train_root, names)
    if not ({'proposals.rescorer', 'refiner.checkpoint'} & set(missing)):
        return result
    # detections and tracks only
    settings = replace(s, proposals=ProposalSettings(), refiner=None)
    dirs = {n: os.path.join(train_root, n) for n in names}
    keys = {n: labeler.stage_keys(dirs[n], settings) for n in names}
    if s.detector.batch:
        from .detector import run_batch_detector
        result.stages['train detect'] = run_batch_detector(s.detector, train_root, layout,
                                                           names, keys, resume,
                                                           labeler.launcher)
        print(result.stages['train detect'].line())
    from ...utils.processes import run_jobs
    mine = names[rank::world]
    print(f'[autolabel] training data: detections and tracks of {len(mine)} sequence(s) of '
          f'{train_root}')
    jobs = [(dirs[n], layout, settings, keys[n], resume, strict) for n in mine]
    outcomes = gather_outcomes(dict(zip(mine, run_jobs(stages.sequence_job, jobs,
                                                       labeler.workers))))
    # the batch detector's summary is printed above; tally the per-sequence stages
    done = ('track',) if s.detector.batch else ('detect', 'track')
    tally({n: o if 'error' in o else {f'train {k}': o[k] for k in done}
           for n, o in outcomes.items()}, [f'train {k}' for k in done], result)
    if world > 1:
        barrier()
    good = [n for n in names if up_to_date(layout.stage_file('tracks', n), keys[n]['track'])]
    manifest = layout.training_manifest()
    if rank == 0:
        _fit_proposals(labeler, train_root, layout, good, missing, result)
        if 'refiner.checkpoint' in missing:
            _train_track_data(labeler, train_root, layout, good, manifest, result)
    if world > 1:
        barrier()
    if 'refiner.checkpoint' in missing:
        result.stages['train refiner'] = _train_runner(
            'refiner', labeler, s.refiner.to_dict(), layout.path('work_refiner_train'),
            resume, dict(ann_file=manifest), train_root, good)
    return result


def _labelled_sequences(train_root: str, result: TrainingResult, strict: bool) -> List[str]:
    """The sequences of ``train_root`` with GT boxes in every frame (others are errors)."""
    names = list_sequences(train_root)
    if not names:
        raise ValueError(f'train_root {train_root}: no sequences (directories with '
                         'sequence.pkl)')
    good = []
    for n in names:
        try:
            seq = read_sequence(os.path.join(train_root, n))
            if any(f.gt is None for f in seq.frames):
                raise ValueError(f'train_root {train_root}: sequence {n!r} has frames without '
                                 'GT (training needs labelled sequences)')
            good.append(n)
        except (ValueError, OSError) as err:
            if strict:
                raise
            result.errors[n] = f'{type(err).__name__}: {err}'
            print(f'[autolabel] training sequence {n}: skipped: {result.errors[n]}')
    if not good:
        raise ValueError(f'train_root {train_root}: no usable training sequence '
                         f'({result.errors})')
    return good


def _fit_proposals(labeler, train_root: str, layout: RunLayout, names: List[str],
                   missing: dict, result: TrainingResult) -> None:
    """Rank 0: fit and write a missing rescorer; write the refiner's training proposals."""
    from ...postprocess import TrackRescorer, crossfit_rescore, smooth_trackset, track_labels
    start = time.perf_counter()
    prop = labeler.settings.proposals
    sets = [TrackSet.load(layout.stage_file('tracks', n)) for n in names]
    if prop.rescorer:
        labels = [track_labels(ts, read_sequence(os.path.join(train_root, n)))
                  for ts, n in zip(sets, names)]
        if 'refiner.checkpoint' in missing:
            if len(sets) < 2:
                raise ValueError(f'train_root {train_root}: cross-fitted rescoring of the '
                                 f'refiner\'s training proposals needs >= 2 sequences, got '
                                 f'{len(sets)}')
            fit = crossfit_rescore(sets, labels, folds=2)
            model, sets = fit.model, fit.rescored
        else:
            model = TrackRescorer().fit(sets, labels)
        if 'proposals.rescorer' in missing:
            path = prop.rescorer
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            with atomic_write(path, 'wb') as fh:
                pickle.dump(model, fh)
            summ = StageSummary('train rescorer', run=1, seconds=time.perf_counter() - start,
                                tracks=sum(len(ts) for ts in sets))
            _record(path, train_root, names, summ, labeler, 'proposals.rescorer')
            result.stages[summ.name] = summ
            print(summ.line() + f' -> {path}')
    if 'refiner.checkpoint' in missing:
        os.makedirs(layout.path('train_proposals'), exist_ok=True)
        for n, ts in zip(names, sets):
            if prop.smoothing_window:
                ts = smooth_trackset(ts, int(prop.smoothing_window))
            ts.save(layout.stage_file('train_proposals', n))


def _data_job(job) -> dict:
    import torch
    torch.set_num_threads(1)
    seq_dir, prop_path, out_path, options = job
    return stages.build_track_data(read_sequence(seq_dir), TrackSet.load(prop_path), out_path,
                                   options)


def _train_track_data(labeler, train_root: str, layout: RunLayout, names: List[str],
                      manifest: str, result: TrainingResult) -> None:
    """Rank 0: the track databases (with GT) of the training proposals and their manifest."""
    from ...utils.processes import run_jobs
    start = time.perf_counter()
    os.makedirs(layout.path('trackdata'), exist_ok=True)
    jobs = [(os.path.join(train_root, n), layout.stage_file('train_proposals', n),
             layout.stage_file('trackdata', n), labeler.settings.track_data) for n in names]
    print(f'[autolabel] training data: track databases of {len(jobs)} sequence(s)')
    entries = run_jobs(_data_job, jobs, labeler.workers)
    with atomic_write(manifest, 'w') as fh:
        json.dump(dict(split='train', sequences=entries,
                       meta=dict(seq_root=os.path.abspath(train_root))), fh, indent=1)
    summ = StageSummary('train trackdata', run=len(entries), seconds=time.perf_counter() - start,
                        tracks=sum(e['tracks'] for e in entries),
                        boxes=sum(e['proposals'] for e in entries))
    result.stages[summ.name] = summ
    print(summ.line())


def _train_runner(what: str, labeler, model_cfg: dict, work_dir: str, resume: bool,
                  dataset: dict, train_root: str, names: List[str]) -> StageSummary:
    """Train ``model_cfg['config']`` (``what``: detector or refiner) in mmengine's train loop
    with ``dataset`` merged into its ``train_dataloader.dataset`` and no validation; copy the
    last checkpoint to ``model_cfg['checkpoint']`` (rank 0)."""
    from mmengine.dist import get_dist_info
    from mmengine.runner import Runner

    from ..runner import load_config, retarget_dataset, without_hooks
    start = time.perf_counter()
    cfg = load_config(model_cfg['config'], work_dir=work_dir,
                      cfg_options=model_cfg.get('cfg_options') or None, launcher=labeler.launcher)
    cfg.train_dataloader.dataset = retarget_dataset(cfg.train_dataloader.dataset, **dataset)
    for key in ('val_dataloader', 'val_cfg', 'val_evaluator', 'test_dataloader', 'test_cfg',
                'test_evaluator'):
        cfg[key] = None
    without_hooks(cfg, 'BidirectionalTrackingHook')
    cfg.load_from = None
    last = os.path.join(work_dir, 'last_checkpoint')
    cfg.resume = bool(resume and os.path.isfile(last))
    print(f'[autolabel] training {model_cfg["config"]} on {len(names)} sequence(s) of '
          f'{train_root} -> {work_dir}' + (' (resumed)' if cfg.resume else ''))
    Runner.from_cfg(cfg).train()
    summ = StageSummary(f'train {what}', run=1, seconds=time.perf_counter() - start)
    if get_dist_info()[0] == 0:
        with open(last) as fh:
            trained = fh.read().strip()
        dest = model_cfg['checkpoint']
        os.makedirs(os.path.dirname(os.path.abspath(dest)), exist_ok=True)
        tmp = dest + '.tmp'
        shutil.copyfile(trained, tmp)
        os.replace(tmp, dest)
        _record(dest, train_root, names, summ, labeler, f'{what}.checkpoint')
        print(summ.line() + f' -> {dest}')
    return summ


def _record(path: str, train_root: str, names: List[str], summ: StageSummary,
            labeler, fld: str) -> None:
    with atomic_write(path + '.trained_on.json', 'w') as fh:
        json.dump(dict(train_root=os.path.abspath(train_root), sequences=names,
                       seconds=round(summ.seconds, 1),
                       inputs=model_inputs(labeler.settings, labeler.file_keys)[fld]),
                  fh, indent=1)
