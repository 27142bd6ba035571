"""Auto-labelling in one call: raw LiDAR sequences → labels (detector → tracker → proposals →
track databases → refiner (+ Track TTA) → post-processing → exports → report).

``AutoLabeler(cfg).run(seq_root, out_dir)``; ``cfg`` is an mmengine config (file path, dict or
``Config``) with the keys of ``configs/_base_/autolabel.py``: ``detector``, ``tracker``,
``proposals``, ``track_data``, ``refiner`` (``config``, ``checkpoint``, ``tta``, optional
``cfg_options``; None: labels from the proposals), ``postprocess`` (list of ``TASK_UTILS``
steps), ``report``.

Output layout (``out_dir``)::

    detections/<seq>.npz   tracks/<seq>.npz   proposals/<seq>.npz   trackdata/<seq>.npz
    refined/<seq>.npz      final/<seq>.npz    (TrackSets, world frame)
    labels/<seq>/sequence.pkl   (the input's infos with the predicted instances, ego frame)
    det3d_samples/<seq>.pkl     infos.pkl   waymo_pred.npz   (exports, see .exports)
    report.md   report.html   report/*.png   manifest.json   errors.json

**Resumable per (stage, sequence)**: every output ``X`` is written atomically and then its
key file ``X.key.json`` (the stage's settings chained with its upstream key — the sequence
index bytes, the detections source, the refiner config and checkpoint bytes); with
``resume=True`` an output whose key file matches is kept, anything else is redone, so a run
killed at any point and restarted redoes only unfinished or invalidated work.

**Distributed**: with ``launcher='pytorch'`` (``torchrun``) the per-sequence stages are
sharded over the ranks (sequence ``k`` on rank ``k mod world``), the refiner runs in
mmengine's test loop over all ranks, and rank 0 writes the run-wide exports and the report.

A sequence that fails (bad input) is reported in ``errors.json`` and the report and skipped;
``strict=True`` raises instead.
"""
import os
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional

from mmengine.config import Config

from ..sequences import list_sequences, read_sequence
from ..structures import SequenceDetections, TrackSet
from . import autolabel_stages as stages
from .autolabel_records import (
    StageSummary,
    counts_of,
    file_key,
    gather_outcomes,
    recorded_counts,
    stage_key,
    tally,
    up_to_date,
    write_key,
)
from .autolabel_training import missing_models, stale_models, train_missing_models

#: per-sequence stages in order, with their output folder and file suffix
SEQUENCE_STAGES = (('detect', 'detections', '.npz'), ('track', 'tracks', '.npz'),
                   ('proposals', 'proposals', '.npz'), ('trackdata', 'trackdata', '.npz'))


@dataclass
class AutoLabelResult:
    """Result of :meth:`AutoLabeler.run`: per-stage summaries (training stages first when
    models were trained), failed sequences (``{name: message}``), the labelled sequence
    names, the report path and the quality table (rank 0)."""

    stages: Dict[str, StageSummary] = field(default_factory=dict)
    errors: Dict[str, str] = field(default_factory=dict)
    sequences: List[str] = field(default_factory=list)
    report: Optional[str] = None
    #: the all-stages quality table (text) when the sequences carry GT (rank 0)
    quality: Optional[str] = None
    #: training sequences that failed (``train_root``; skipped)
    training_errors: Dict[str, str] = field(default_factory=dict)
    #: existing model files trained from other settings than this run's (printed as warnings)
    stale_models: List[str] = field(default_factory=list)


def stage_list(settings: dict) -> tuple:
    """The per-sequence stages a run needs (no track databases without a refiner)."""
    return SEQUENCE_STAGES if settings['refiner'] is not None else SEQUENCE_STAGES[:3]


def sequence_job(job) -> dict:
    """Run the per-sequence stages (detect → trackdata) of one sequence in this process;
    returns ``{stage: (ran, seconds, counts)}`` or ``{'error': message}``."""
    import torch
    torch.set_num_threads(1)
    seq_dir, out_dir, settings, keys, resume, strict = job
    out = {}
    todo = stage_list(settings)
    try:
        seq = read_sequence(seq_dir)
        prev = None
        for i, (name, folder, suffix) in enumerate(todo):
            path = os.path.join(out_dir, folder, seq.name + suffix)
            ran_before = (name == 'detect' and
                          settings['detector']['type'] in stages.BATCH_DETECTOR_TYPES)
            if (resume or ran_before) and up_to_date(path, keys[name]):
                out[name] = (False, 0.0, recorded_counts(path))
                prev = None  # read again only if a later stage runs
                continue
            if prev is None and i > 0:
                before = os.path.join(out_dir, todo[i - 1][1], seq.name + '.npz')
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


def _run_stage(name: str, seq, prev, path: str, settings: dict):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if name == 'detect':
        out = stages.detect(seq, settings['detector'])
    elif name == 'track':
        out = stages.track(seq, prev, settings['tracker'])
    elif name == 'proposals':
        out = stages.proposals(prev, settings['proposals'])
    else:
        return stages.build_track_data(seq, prev, path, settings['track_data'])
    out.save(path)
    return out


class AutoLabeler:
    """Auto-labelling of many sequences with one config (see module docstring).

    Args:
        cfg: config path, dict or ``mmengine.Config`` (``configs/autolabel/``).
        launcher: ``'none'`` or ``'pytorch'`` / ``'slurm'`` (mmengine's ``init_dist``).
        workers: worker processes for the per-sequence stages (one thread each).
        train_root: labelled sequences (GT in every frame) to train the models the config
            names but that do not exist yet (detector checkpoint, rescorer, refiner
            checkpoint; :mod:`.autolabel_training`) before :meth:`run` labels; None: every
            model file must exist.
    """

    def __init__(self, cfg, *, launcher: str = 'none', workers: int = 1,
                 train_root: Optional[str] = None) -> None:
        if isinstance(cfg, (str, os.PathLike)):
            cfg = Config.fromfile(os.fspath(cfg))
        elif isinstance(cfg, dict):
            cfg = Config(cfg)
        self.cfg = cfg
        self.launcher, self.workers = launcher, max(1, int(workers))
        self.settings = dict(
            detector=stages.check_detector_cfg(cfg.get('detector')),
            tracker=dict(cfg.get('tracker') or dict(type='BidirectionalImmortalTracker')),
            proposals=dict(cfg.get('proposals') or {}),
            track_data=dict(cfg.get('track_data') or {}),
            refiner=_refiner_cfg(cfg.get('refiner')),
            postprocess=list(cfg.get('postprocess') or []),
            report=dict(cfg.get('report') or {}),
            export=_export_cfg(cfg.get('export')))
        ref = self.settings['refiner']
        if ref is not None:
            if not os.path.isfile(ref['config']):
                raise ValueError(f'refiner.config: no file {ref["config"]!r} (set refiner=None '
                                 'to label with the proposals)')
            if not ref.get('checkpoint'):
                raise ValueError('refiner.checkpoint: required (the file to load, or to write '
                                 'when training with train_root)')
        self.train_root = train_root
        missing = missing_models(self.settings)
        if missing and train_root is None:
            raise ValueError('; '.join(f'{k}: no file {p!r}' for k, p in missing)
                             + ' (give train_root / --train-root to train them on labelled '
                             'sequences first; set refiner=None to label with the proposals)')

    # ------------------------------------------------------------------ keys
    def stage_keys(self, seq_dir: str, settings: Optional[dict] = None) -> Dict[str, str]:
        """The chained key of every stage of one sequence (``settings``: this labeler's, or
        a variant of them, as the training data's)."""
        from ..sequences.sequence_format import INFO_FILE
        s = settings or self.settings
        det = dict(s['detector'])
        if det['type'] == 'results':
            det['bytes'] = self._file_keys(det['path'])
        elif det['type'] == 'directory':
            det['bytes'] = file_key(os.path.join(
                det['path'], os.path.basename(os.path.normpath(seq_dir)) + '.npz'))
        elif det['type'] == 'mmdet3d':
            det['bytes'] = self._file_keys(det['config'], det['checkpoint'])
        keys = {'detect': stage_key(det, file_key(os.path.join(seq_dir, INFO_FILE)))}
        keys['track'] = stage_key(s['tracker'], keys['detect'])
        keys['proposals'] = stage_key(
            [s['proposals'], self._file_keys(s['proposals'].get('rescorer'))], keys['track'])
        keys['trackdata'] = stage_key(s['track_data'], keys['proposals'])
        ref = s['refiner']
        keys['refine'] = stage_key(None if ref is None else [
            ref, self._file_keys(ref['config'], ref['checkpoint'])],
            keys['trackdata'] if ref else keys['proposals'])
        keys['postprocess'] = stage_key(s['postprocess'], keys['refine'])
        op = s['export'].get('operating_point')
        keys['export'] = stage_key(['export-v3', self._file_keys(op)],  # v3: operating point
                                   keys['postprocess'])
        return keys

    def provenance(self) -> dict:
        """What makes this labeller's labels (:func:`~.provenance.build_provenance`), with
        the operating point when its file exists."""
        from .provenance import build_provenance
        prov = build_provenance(self.settings, self._file_keys)
        point = self.operating_point()
        prov['operating_point'] = None if point is None else dict(
            thresholds=point['thresholds'], metric=point.get('metric'),
            chosen_on=point.get('chosen_on'))
        return prov

    def operating_point(self) -> Optional[dict]:
        """The stored operating point (:mod:`.operating_point`), None when none is set or
        its file does not exist yet."""
        from .operating_point import read_operating_point
        path = self.settings['export'].get('operating_point')
        return read_operating_point(path) if path and os.path.isfile(path) else None

    def _file_keys(self, *paths: Optional[str]) -> str:
        """Keys of the files' bytes, each file read once per labeler (not once per
        sequence)."""
        cache = self.__dict__.setdefault('_file_key_cache', {})
        for p in paths:
            if p not in cache:
                cache[p] = file_key(p)
        return '+'.join(cache[p] for p in paths)

    # ------------------------------------------------------------------ run
    def run(self, seq_root: str, out_dir: str, *, resume: bool = False,
            strict: bool = False) -> AutoLabelResult:
        """Label every sequence under ``seq_root`` into ``out_dir`` (see module docstring)."""
        from mmengine.dist import barrier, get_dist_info

        from ..utils.processes import run_jobs
        from .autolabel_finish import finish_sequences, refine, write_run_outputs
        from .config import init_distributed
        init_distributed(self.launcher)
        rank, world = get_dist_info()
        names = list_sequences(seq_root)
        if not names:
            raise ValueError(f'seq_root {seq_root}: no sequences (directories with '
                             'sequence.pkl)')
        os.makedirs(out_dir, exist_ok=True)
        result = AutoLabelResult(sequences=[])
        if self.train_root is not None:
            trained = train_missing_models(self, self.train_root,
                                           os.path.join(out_dir, 'training'), resume=resume,
                                           strict=strict)
            result.stages.update(trained.stages)
            result.training_errors = trained.errors
            self.__dict__.pop('_file_key_cache', None)  # the model files changed
        result.stale_models = stale_models(self.settings, self._file_keys)
        for msg in result.stale_models if rank == 0 else []:
            print(f'[autolabel] warning: {msg}')
        dirs = {n: os.path.join(seq_root, n) for n in names}
        keys = {n: self.stage_keys(dirs[n]) for n in names}
        if self.settings['detector']['type'] in stages.BATCH_DETECTOR_TYPES:
            from .autolabel_detector import run_detector
            readable = []
            for n in names:  # one bad sequence must not stop the detector stage
                try:
                    read_sequence(dirs[n])
                    readable.append(n)
                except (ValueError, OSError) as err:
                    if strict:
                        raise
                    result.errors[n] = f'{type(err).__name__}: {err}'
            result.stages['detector'] = run_detector(self, seq_root, out_dir, readable, keys,
                                                     resume)
            print(result.stages['detector'].line())
        mine = names[rank::world]
        jobs = [(dirs[n], out_dir, self.settings, keys[n], resume, strict) for n in mine]
        todo = stage_list(self.settings)
        print(f'[autolabel] {len(names)} sequence(s) in {seq_root}; rank {rank}/{world}: '
              f'{len(mine)}; per-sequence stages ({", ".join(s[0] for s in todo)})')
        outcomes = gather_outcomes(dict(zip(mine, run_jobs(sequence_job, jobs, self.workers))))
        tally(outcomes, [t[0] for t in todo], result)
        for n, msg in result.errors.items():
            print(f'[autolabel] {n}: skipped: {msg}')
        if world > 1:
            barrier()
        # every rank: the sequences whose per-sequence stages are finished (on any rank)
        last, folder, suffix = todo[-1]
        good = [n for n in names if up_to_date(os.path.join(out_dir, folder, n + suffix),
                                               keys[n][last])]
        result.stages['refine'] = refine(self, seq_root, out_dir, good, keys, resume)
        print(result.stages['refine'].line())
        if world > 1:
            barrier()
        finish_sequences(self, seq_root, out_dir, [n for n in good if n in mine], keys, resume,
                         strict, result)
        if world > 1:
            barrier()
        if rank == 0:
            result.sequences = [n for n in good if n not in result.errors]
            result.report = write_run_outputs(self, seq_root, out_dir, result, keys)
        return result


def _export_cfg(cfg) -> dict:
    """The ``export`` section: ``operating_point`` (None, or the JSON file of per-class score
    thresholds: read when it exists, chosen and written by a run with GT otherwise)."""
    cfg = dict(cfg or {})
    unknown = sorted(set(cfg) - {'operating_point'})
    if unknown:
        raise ValueError(f'export: unknown key(s) {unknown} (known: operating_point)')
    op = cfg.get('operating_point')
    if op is not None and not isinstance(op, str):
        raise ValueError(f'export.operating_point: a file path or None, got {op!r}')
    return cfg


def _refiner_cfg(ref) -> Optional[dict]:
    """The ``refiner`` config as a plain dict, or None when no refiner is configured."""
    if not ref or not ref.get('config'):
        return None
    return dict(config=ref['config'], checkpoint=ref.get('checkpoint'),
                tta=bool(ref.get('tta', False)), cfg_options=dict(ref.get('cfg_options') or {}))
