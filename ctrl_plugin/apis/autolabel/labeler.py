"""Auto-labelling in one call: raw LiDAR sequences → labels (detector → tracker → proposals →
track databases → refiner (+ Track TTA) → post-processing → exports → report).

``AutoLabeler.from_config(cfg).run(seq_root, out_dir)``; ``cfg`` is an mmengine config (file
path, dict or ``Config``) with the keys of ``configs/_base_/autolabel.py``, read once into
:class:`~.settings.AutoLabelSettings`. Outputs: :class:`~.layout.RunLayout`.

**Resumable per (stage, sequence)**: every output ``X`` is written atomically and then its
key file ``X.key.json`` (the stage's settings chained with its upstream key — the sequence
index bytes, the detector source's files, the refiner config and checkpoint bytes); with
``resume=True`` an output whose key file matches is kept, anything else is redone, so a run
killed at any point and restarted redoes only unfinished or invalidated work.

**Distributed**: with ``launcher='pytorch'`` (``torchrun``) the per-sequence stages are
sharded over the ranks (sequence ``k`` on rank ``k mod world``), the refiner runs in
mmengine's test loop over all ranks, and rank 0 writes the run-wide exports and the report.

A sequence that fails (bad input) is reported in ``errors.json`` and the report and skipped;
``strict=True`` raises instead.
"""
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional

from mmengine.config import Config

from ...sequences import list_sequences, read_sequence
from .layout import RunLayout
from .records import FileKeys, StageSummary, gather_outcomes, stage_key, tally, up_to_date
from .settings import AutoLabelSettings
from .stages import sequence_job, stage_list
from .training import missing_models, stale_models, train_missing_models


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


class AutoLabeler:
    """Auto-labelling of many sequences with one config (see module docstring).

    Args:
        cfg: config path, dict or ``mmengine.Config`` (``configs/autolabel/``).
        launcher: ``'none'`` or ``'pytorch'`` / ``'slurm'`` (mmengine's ``init_dist``).
        workers: worker processes for the per-sequence stages (one thread each).
        train_root: labelled sequences (GT in every frame) to train the models the config
            names but that do not exist yet (detector checkpoint, rescorer, refiner
            checkpoint; :mod:`.training`) before :meth:`run` labels; None: every model file
            must exist.
    """

    def __init__(self, cfg, *, launcher: str = 'none', workers: int = 1,
                 train_root: Optional[str] = None) -> None:
        if isinstance(cfg, (str, os.PathLike)):
            cfg = Config.fromfile(os.fspath(cfg))
        elif isinstance(cfg, dict):
            cfg = Config(cfg)
        self.cfg = cfg
        self.launcher, self.workers = launcher, max(1, int(workers))
        self.settings = AutoLabelSettings.from_config(cfg)
        self.file_keys = FileKeys()
        self.train_root = train_root
        missing = missing_models(self.settings)
        if missing and train_root is None:
            raise ValueError('; '.join(f'{k}: no file {p!r}' for k, p in missing)
                             + ' (give train_root / --train-root to train them on labelled '
                             'sequences first; set refiner=None to label with the proposals)')

    @classmethod
    def from_config(cls, cfg, **kwargs) -> 'AutoLabeler':
        """The labeller of a config (path, dict or ``Config``); ``kwargs`` as the class."""
        return cls(cfg, **kwargs)

    # ------------------------------------------------------------------ keys
    def stage_keys(self, seq_dir: str, settings: Optional[AutoLabelSettings] = None
                   ) -> Dict[str, str]:
        """The chained key of every stage of one sequence (``settings``: this labeler's, or
        a variant of them, as the training data's)."""
        from ...sequences.sequence_format import INFO_FILE
        s = settings or self.settings
        fk = self.file_keys
        keys = {'detect': stage_key(s.detector.key(seq_dir, fk),
                                    fk(os.path.join(seq_dir, INFO_FILE)))}
        keys['track'] = stage_key(s.tracker, keys['detect'])
        keys['proposals'] = stage_key([s.proposals.to_dict(), fk(s.proposals.rescorer)],
                                      keys['track'])
        keys['trackdata'] = stage_key(s.track_data, keys['proposals'])
        ref = s.refiner
        keys['refine'] = stage_key(None if ref is None else [
            ref.to_dict(), fk(ref.config, ref.checkpoint)],
            keys['trackdata'] if ref else keys['proposals'])
        keys['postprocess'] = stage_key(list(s.postprocess), keys['refine'])
        keys['export'] = stage_key(['export-v3', fk(s.export.operating_point)],
                                   keys['postprocess'])
        return keys

    def provenance(self) -> dict:
        """What makes this labeller's labels (:func:`~.provenance.build_provenance`), with
        the operating point when its file exists."""
        from .provenance import build_provenance
        prov = build_provenance(self.settings, self.file_keys)
        point = self.operating_point()
        prov['operating_point'] = None if point is None else dict(
            thresholds=point['thresholds'], metric=point.get('metric'),
            chosen_on=point.get('chosen_on'))
        return prov

    def operating_point(self) -> Optional[dict]:
        """The stored operating point (:mod:`.operating_point`), None when none is set or
        its file does not exist yet."""
        from .operating_point import read_operating_point
        path = self.settings.export.operating_point
        return read_operating_point(path) if path and os.path.isfile(path) else None

    # ------------------------------------------------------------------ run
    def run(self, seq_root: str, out_dir: str, *, resume: bool = False,
            strict: bool = False) -> AutoLabelResult:
        """Label every sequence under ``seq_root`` into ``out_dir`` (see module docstring):
        train missing models, detect (batch sources), the per-sequence stages, refine,
        post-process and export, the run-wide outputs."""
        from mmengine.dist import barrier, get_dist_info

        from ..runner import init_distributed
        from .finish import finish_sequences, write_run_outputs
        from .refine import refine
        init_distributed(self.launcher)
        rank, world = get_dist_info()
        names = list_sequences(seq_root)
        if not names:
            raise ValueError(f'seq_root {seq_root}: no sequences (directories with '
                             'sequence.pkl)')
        layout = RunLayout(out_dir)
        os.makedirs(out_dir, exist_ok=True)
        result = AutoLabelResult(sequences=[])
        self._train(layout, resume, strict, result)
        dirs = {n: os.path.join(seq_root, n) for n in names}
        keys = {n: self.stage_keys(dirs[n]) for n in names}
        self._detect_batch(seq_root, layout, names, dirs, keys, resume, strict, result)
        mine = names[rank::world]
        good = self._per_sequence(seq_root, layout, names, mine, dirs, keys, resume, strict,
                                  result)
        result.stages['refine'] = refine(self.settings, seq_root, layout, good, keys, resume,
                                         self.launcher)
        print(result.stages['refine'].line())
        if world > 1:
            barrier()
        finish_sequences(self, seq_root, layout, [n for n in good if n in mine], keys, resume,
                         strict, result)
        if world > 1:
            barrier()
        if rank == 0:
            result.sequences = [n for n in good if n not in result.errors]
            result.report = write_run_outputs(self, seq_root, layout, result, keys)
        return result

    def _train(self, layout: RunLayout, resume: bool, strict: bool,
               result: AutoLabelResult) -> None:
        """Train the missing models (``train_root``) and warn about stale ones."""
        from mmengine.dist import get_dist_info
        if self.train_root is not None:
            trained = train_missing_models(self, self.train_root, layout.training(),
                                           resume=resume, strict=strict)
            result.stages.update(trained.stages)
            result.training_errors = trained.errors
            self.file_keys.forget()  # the model files changed
        result.stale_models = stale_models(self.settings, self.file_keys)
        for msg in result.stale_models if get_dist_info()[0] == 0 else []:
            print(f'[autolabel] warning: {msg}')

    def _detect_batch(self, seq_root, layout, names, dirs, keys, resume, strict,
                      result) -> None:
        """A batch detector source over every readable sequence."""
        if not self.settings.detector.batch:
            return
        from .detector import run_batch_detector
        readable = []
        for n in names:  # one bad sequence must not stop the detector stage
            try:
                read_sequence(dirs[n])
                readable.append(n)
            except (ValueError, OSError) as err:
                if strict:
                    raise
                result.errors[n] = f'{type(err).__name__}: {err}'
        result.stages['detector'] = run_batch_detector(
            self.settings.detector, seq_root, layout, readable, keys, resume, self.launcher)
        print(result.stages['detector'].line())

    def _per_sequence(self, seq_root, layout, names, mine, dirs, keys, resume, strict,
                      result) -> List[str]:
        """The per-sequence stages of this rank's sequences; returns the sequences (of every
        rank) whose per-sequence stages are finished."""
        from mmengine.dist import barrier, get_dist_info

        from ...utils.processes import run_jobs
        rank, world = get_dist_info()
        jobs = [(dirs[n], layout, self.settings, keys[n], resume, strict) for n in mine]
        todo = stage_list(self.settings)
        print(f'[autolabel] {len(names)} sequence(s) in {seq_root}; rank {rank}/{world}: '
              f'{len(mine)}; per-sequence stages ({", ".join(s[0] for s in todo)})')
        outcomes = gather_outcomes(dict(zip(mine, run_jobs(sequence_job, jobs, self.workers))))
        tally(outcomes, [t[0] for t in todo], result)
        for n, msg in result.errors.items():
            print(f'[autolabel] {n}: skipped: {msg}')
        if world > 1:
            barrier()
        last, folder = todo[-1]
        return [n for n in names if up_to_date(layout.stage_file(folder, n), keys[n][last])]
