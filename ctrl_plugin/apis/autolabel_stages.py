"""The per-sequence stages of auto-labelling as pure functions (no runner, no registry state).

Every function takes one :class:`~ctrl_plugin.structures.Sequence` (ego-frame points and
poses; GT optional) and what the stage before it produced, and returns this stage's output:

=============  =========================================================================
stage          output (world frame for tracks; LiDAR boxes ``(x, y, z_bottom, l, w, h,
               yaw)``)
=============  =========================================================================
detect         :class:`SequenceDetections` (ego frames)
track          :class:`TrackSet`
proposals      :class:`TrackSet` (rescored and/or smoothed tracks: the refiner's input)
trackdata      a track database file (see :mod:`ctrl_plugin.track_database`)
postprocess    :class:`TrackSet` (empty-box removal, TCO, … in order)
=============  =========================================================================

The refine stage runs the refiner checkpoint in mmengine's test loop over many sequences at
once (:mod:`.autolabel_finish`), and so do the ``results`` / ``mmdet3d`` detector sources
(:mod:`.autolabel_detector`).
"""
import os
import pickle
from typing import List, Optional

from ..structures import Sequence, SequenceDetections, TrackSet, check_detections_match

#: detector sources of the ``detector`` config
DETECTOR_TYPES = ('simulated', 'directory', 'results', 'mmdet3d')
#: sources detected for all sequences at once before the per-sequence stages
#: (:mod:`.autolabel_detector`): the results pickle is read once, the detector runs once
BATCH_DETECTOR_TYPES = ('results', 'mmdet3d')


def check_detector_cfg(cfg: dict) -> dict:
    """The ``detector`` config, checked: ``type`` one of :data:`DETECTOR_TYPES`;
    ``simulated``: optional ``preset`` and ``seed``; ``directory``: ``path`` of
    ``<sequence>.npz`` detection files; ``results``: ``path`` of an mmdet3d ``DumpResults``
    pickle; ``mmdet3d``: ``config`` and ``checkpoint`` of any mmdet3d detector (run in
    mmengine's test loop, :mod:`.autolabel_detector`; a missing checkpoint is trained with
    ``train_root``, :mod:`.autolabel_training`), optional ``cfg_options``. Raises
    ``ValueError`` naming the field."""
    cfg = dict(cfg or {})
    kind = cfg.get('type')
    if kind not in DETECTOR_TYPES:
        raise ValueError(f'detector.type: expected one of {DETECTOR_TYPES}, got {kind!r}')
    if kind in ('directory', 'results') and not cfg.get('path'):
        raise ValueError(f'detector.path: required for detector type {kind!r}')
    if kind == 'directory' and not os.path.isdir(cfg['path']):
        raise ValueError(f'detector.path: no directory {cfg["path"]}')
    if kind == 'results' and not os.path.isfile(cfg['path']):
        raise ValueError(f'detector.path: no results file {cfg["path"]}')
    if kind == 'mmdet3d':
        if not cfg.get('config') or not os.path.isfile(cfg['config']):
            raise ValueError(f'detector.config: no file {cfg.get("config")!r}')
        if not cfg.get('checkpoint'):
            raise ValueError('detector.checkpoint: required (the file to load, or to write '
                             'when training with train_root)')
    return cfg


def detect(seq: Sequence, cfg: dict) -> SequenceDetections:
    """Base detections of ``seq`` from a per-sequence source (:func:`check_detector_cfg`:
    ``simulated`` or ``directory``)."""
    kind = cfg['type']
    if kind == 'simulated':
        from ..simulation import DEFAULT_PRESET, DETECTOR_PRESETS, SimulatedDetector
        if any(f.gt is None for f in seq.frames):
            raise ValueError(f'sequence {seq.name!r}: the simulated detector needs GT in every '
                             'frame (it perturbs the GT); use detector.type="directory" or '
                             '"results" for unlabelled sequences')
        preset = cfg.get('preset', DEFAULT_PRESET)
        if preset not in DETECTOR_PRESETS:
            raise ValueError(f'detector.preset: unknown {preset!r}; choose from '
                             f'{sorted(DETECTOR_PRESETS)}')
        det = SimulatedDetector(config=DETECTOR_PRESETS[preset], seed=int(cfg.get('seed', 0)))
        return det.detect_sequence(seq)
    if kind in BATCH_DETECTOR_TYPES:
        raise ValueError(f'sequence {seq.name!r}: the {kind} detector stage wrote no '
                         'detections for it (see the detector stage above)')
    path = os.path.join(cfg['path'], f'{seq.name}.npz')
    if not os.path.isfile(path):
        raise FileNotFoundError(f'detector.path {cfg["path"]}: no detections of sequence '
                                f'{seq.name!r} ({seq.name}.npz)')
    det = SequenceDetections.load(path)
    check_detections_match(det, seq.name, seq.timestamps, f'detections of {seq.name!r}')
    return det


def track(seq: Sequence, detections: SequenceDetections, cfg: dict) -> TrackSet:
    """Track ``detections`` with the tracker of config ``cfg`` (``TASK_UTILS``)."""
    from mmdet3d.registry import TASK_UTILS

    from ..tracking import track_sequence
    return track_sequence(detections, seq.timestamps, seq.poses, TASK_UTILS.build(dict(cfg)),
                          seq.name)


def proposals(trackset: TrackSet, cfg: Optional[dict]) -> TrackSet:
    """The refiner's proposals: ``cfg`` = ``dict(rescorer=PATH or None, smoothing_window=N or
    None)`` (rescoring first, then temporal smoothing, as the main job's
    ``smoothed_rescored``); None: the tracks themselves. The rescorer file is a pickle written
    by ``tools/rescore_tracks.py`` (load only files you wrote yourself)."""
    if not cfg or not (cfg.get('rescorer') or cfg.get('smoothing_window')):
        return trackset
    from ..postprocess import smooth_trackset
    if cfg.get('rescorer'):
        with open(cfg['rescorer'], 'rb') as fh:
            trackset = pickle.load(fh).rescore(trackset)
    if cfg.get('smoothing_window'):
        trackset = smooth_trackset(trackset, int(cfg['smoothing_window']))
    return trackset


def build_track_data(seq: Sequence, trackset: TrackSet, out_path: str, options: dict) -> dict:
    """Write the track database of ``trackset`` to ``out_path``; returns its manifest entry.
    ``options``: ``extra_width``, ``max_points``, ``seed`` (as ``tools/create_track_data.py``;
    GT is attached when every frame has it)."""
    from ..track_database import build_sequence_track_data, write_database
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
