"""The interface every detector source of the auto-labeller implements (no registry here).

A source gives the base detections of a sequence — ego-frame boxes ``(x, y, z_bottom, l, w,
h, yaw)`` as :class:`~ctrl_plugin.structures.SequenceDetections`, one entry per frame — and
says what they depend on, so that the labeller's keyed resume knows when to redo them:

* :meth:`key` — the JSON-able settings + file keys the detections of one sequence are made
  from (chained into every later stage's key);
* :meth:`detect` — per-sequence sources (``batch = False``): the detections of one sequence;
* :meth:`dump_results` — batch sources (``batch = True``): run once over many sequences and
  return an mmdet3d ``DumpResults`` pickle, which the labeller groups per sequence;
* :attr:`checkpoint` / :attr:`config` — a trainable mmdet3d model (``train_root`` trains a
  missing checkpoint), else None;
* :meth:`provenance` — what the exports record (``simulated_from_gt``: the boxes are the GT
  perturbed, not a detector's); the report's headline is written from it.
"""
import os
import warnings
from typing import Callable, List, Optional, Tuple

from ....structures import Sequence, SequenceDetections

FileKeys = Callable[..., str]


def check_keys(source: 'DetectorSource', known) -> None:
    """Drop the keys of ``source.cfg`` the source does not read, with a warning naming them
    (typically keys of another source merged from a ``_base_`` config: replace the dict with
    ``_delete_=True``)."""
    unknown = sorted(set(source.cfg) - set(known))
    if unknown:
        warnings.warn(f'detector ({source.name}): key(s) {unknown} are not read by this source '
                      f'(it reads {", ".join(known)}) and are ignored; left from a _base_ '
                      "config? give the detector dict _delete_=True", stacklevel=3)
        source.cfg = {k: v for k, v in source.cfg.items() if k in known}


def required_path(source: 'DetectorSource', kind: str) -> str:
    """``source.cfg['path']``, which must name an existing ``kind`` (``'directory'``, else a
    file so described); ``ValueError`` naming ``detector.path`` otherwise."""
    path = source.cfg.get('path')
    if not path:
        raise ValueError(f"detector.path: required for detector type '{source.name}'")
    if not (os.path.isdir(path) if kind == 'directory' else os.path.isfile(path)):
        raise ValueError(f'detector.path: no {kind} {path}')
    return path


class DetectorSource:
    """Base class of the detector sources. Subclasses take their config keys as keyword
    arguments (``type`` removed), check them in ``__init__`` (``ValueError`` naming
    ``detector.<field>``) and keep them in :attr:`cfg`."""

    #: the registered name (``detector.type``)
    name = ''
    #: detections of all sequences at once, before the per-sequence stages
    batch = False
    #: the boxes are the GT perturbed (a simulation, not a detector)
    simulated_from_gt = False
    #: a trainable model: config and checkpoint paths (None: nothing to train)
    config: Optional[str] = None
    checkpoint: Optional[str] = None

    def __init__(self, **cfg) -> None:
        self.cfg = cfg

    def to_dict(self) -> dict:
        """The source's config as given, with its ``type`` (JSON-able)."""
        return dict(type=self.name, **self.cfg)

    def key(self, seq_dir: str, file_keys: FileKeys) -> dict:
        """What the detections of the sequence at ``seq_dir`` are made from."""
        return self.to_dict()

    def detect(self, seq: Sequence) -> SequenceDetections:
        """The detections of one sequence (per-sequence sources)."""
        raise ValueError(f'sequence {seq.name!r}: the {self.name} detector stage wrote no '
                         'detections for it (see the detector stage above)')

    def dump_results(self, seq_root: str, pending: List[str], work_dir: str,
                     launcher: str) -> Tuple[str, List[str]]:
        """Batch sources: ``(DumpResults pickle, the sequences it covers)`` for the
        ``pending`` sequences of ``seq_root`` (``work_dir``: room for work files)."""
        raise TypeError(f'detector source {self.name!r} is not a batch source')

    def provenance(self, file_keys: FileKeys) -> dict:
        """What the exports record about the detections."""
        return dict(self.to_dict(), simulated_from_gt=self.simulated_from_gt)
