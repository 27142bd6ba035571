"""The settings of an auto-labelling run, read from its config once and checked there (frozen
dataclasses; every error names the config field).

Config keys (``configs/_base_/autolabel.py``): ``detector`` (a registered detector source,
:mod:`.sources`), ``tracker`` (a ``TASK_UTILS`` tracker config), ``proposals``
(:class:`ProposalSettings`), ``track_data`` (track-database options: ``extra_width`` m,
``max_points``, ``seed``), ``refiner`` (:class:`RefinerSettings`, or None: labels from the
proposals), ``postprocess`` (``TASK_UTILS`` step configs, in order), ``report`` (pictures:
``max_sequences``, ``bev_frames``, ``shapes``), ``export`` (:class:`ExportSettings`).
"""
import os
from dataclasses import dataclass, field
from typing import Optional, Tuple

from ...structures import DEFAULT_CLASSES
from .sources import DetectorSource, build_detector_source

KNOWN_KEYS = ('detector', 'tracker', 'proposals', 'track_data', 'refiner', 'postprocess',
              'report', 'export')


def _only(section: str, cfg: dict, known) -> dict:
    cfg = dict(cfg or {})
    unknown = sorted(set(cfg) - set(known))
    if unknown:
        raise ValueError(f'{section}: unknown key(s) {unknown} (known: {", ".join(known)})')
    return cfg


@dataclass(frozen=True)
class ProposalSettings:
    """The refiner's proposals from the tracks (the best points-free baseline).

    Attributes:
        rescorer: pickle of a fitted :class:`~ctrl_plugin.postprocess.TrackRescorer`, or None.
        smoothing_window: frames of the temporal smoothing, or None (none).
    """

    rescorer: Optional[str] = None
    smoothing_window: Optional[int] = None

    def to_dict(self) -> dict:
        """The keys that are set (JSON-able)."""
        return {k: v for k, v in self.__dict__.items() if v is not None}


@dataclass(frozen=True)
class RefinerSettings:
    """The track-centric refiner: an mmdet3d config + checkpoint run in mmengine's test loop.

    Attributes:
        config: the refiner's config file.
        checkpoint: its checkpoint (to load, or to write when training with ``train_root``).
        tta: Track TTA on.
        cfg_options: overrides of the refiner config.
        classes: class names whose tracks take the refiner's boxes; the tracks of every other
            class keep their proposals (for a class where val says the refiner loses to its
            input). None: every class.
    """

    config: str
    checkpoint: str
    tta: bool = False
    cfg_options: dict = field(default_factory=dict)
    classes: Optional[Tuple[str, ...]] = None

    def to_dict(self) -> dict:
        """The fields (JSON-able; ``classes`` only when set, so that the keys of runs
        without it stay what they were)."""
        out = dict(config=self.config, checkpoint=self.checkpoint, tta=self.tta,
                   cfg_options=dict(self.cfg_options))
        if self.classes is not None:
            out['classes'] = list(self.classes)
        return out


@dataclass(frozen=True)
class ExportSettings:
    """Attributes:
        operating_point: JSON file of per-class score thresholds (read when it exists, chosen
            and written by a run whose sequences have GT otherwise), or None (every box).
    """

    operating_point: Optional[str] = None

    def to_dict(self) -> dict:
        """The fields (JSON-able)."""
        return dict(operating_point=self.operating_point)


@dataclass(frozen=True)
class AutoLabelSettings:
    """Everything a run reads from its config (see the module doc)."""

    detector: DetectorSource
    tracker: dict
    proposals: ProposalSettings
    track_data: dict
    refiner: Optional[RefinerSettings]
    postprocess: Tuple[dict, ...]
    report: dict
    export: ExportSettings

    @classmethod
    def from_config(cls, cfg) -> 'AutoLabelSettings':
        """The settings of an mmengine config (or dict); ``ValueError`` naming the field."""
        proposals = _only('proposals', cfg.get('proposals'), ('rescorer', 'smoothing_window'))
        export = _only('export', cfg.get('export'), ('operating_point',))
        op = export.get('operating_point')
        if op is not None and not isinstance(op, str):
            raise ValueError(f'export.operating_point: a file path or None, got {op!r}')
        report = _only('report', cfg.get('report'), ('max_sequences', 'bev_frames', 'shapes'))
        return cls(detector=build_detector_source(cfg.get('detector')),
                   tracker=dict(cfg.get('tracker') or dict(type='BidirectionalImmortalTracker')),
                   proposals=ProposalSettings(**proposals),
                   track_data=dict(cfg.get('track_data') or {}),
                   refiner=_refiner(cfg.get('refiner')),
                   postprocess=tuple(dict(s) for s in cfg.get('postprocess') or []),
                   report=report, export=ExportSettings(**export))

    def to_dict(self) -> dict:
        """JSON-able (the run manifest; :func:`~.provenance.build_provenance`)."""
        return dict(detector=self.detector.to_dict(), tracker=self.tracker,
                    proposals=self.proposals.to_dict(), track_data=self.track_data,
                    refiner=None if self.refiner is None else self.refiner.to_dict(),
                    postprocess=list(self.postprocess), report=self.report,
                    export=self.export.to_dict())


def _refiner(ref) -> Optional[RefinerSettings]:
    ref = _only('refiner', ref, ('config', 'checkpoint', 'tta', 'cfg_options', 'classes'))
    if not ref.get('config'):
        return None
    if not os.path.isfile(ref['config']):
        raise ValueError(f'refiner.config: no file {ref["config"]!r} (set refiner=None to '
                         'label with the proposals)')
    if not ref.get('checkpoint'):
        raise ValueError('refiner.checkpoint: required (the file to load, or to write when '
                         'training with train_root)')
    classes = ref.get('classes')
    if classes is not None:
        if isinstance(classes, str) or not len(classes) or any(
                c not in DEFAULT_CLASSES for c in classes):
            raise ValueError(f'refiner.classes: {classes!r} must be a non-empty list of class '
                             f'names out of {list(DEFAULT_CLASSES)} (or None: every class)')
        classes = tuple(classes)
    return RefinerSettings(config=ref['config'], checkpoint=ref['checkpoint'],
                           tta=bool(ref.get('tta', False)),
                           cfg_options=dict(ref.get('cfg_options') or {}), classes=classes)
