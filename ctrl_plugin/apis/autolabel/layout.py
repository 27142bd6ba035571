"""Where an auto-labelling run writes everything: one :class:`RunLayout` per output folder.

::

    detections/<seq>.npz  tracks/<seq>.npz  proposals/<seq>.npz  trackdata/<seq>.npz
    refined/<seq>.npz     final/<seq>.npz   (TrackSets, world frame; detections ego frame)
    labels/<seq>/sequence.pkl   det3d_samples/<seq>.pkl   (exports, ego frame)
    infos.pkl  infos_all.pkl  waymo_pred.npz  manifest.json  errors.json  quality.txt
    report.md  report.html  report/*.png
    work/ (the refiner's test loop)   work_detector/ (an mmdet3d detector's)
    training/ (a RunLayout of its own: the training sequences' stages, train_proposals/,
               work_detector_train/, work_refiner_train/)

Each ``X`` of a stage has its key file ``X.key.json`` beside it (:mod:`.records`).
"""
import os
from dataclasses import dataclass

#: the per-sequence TrackSet / detection folders, in stage order
STAGE_FOLDERS = ('detections', 'tracks', 'proposals', 'trackdata', 'refined', 'final')


class _RunFile:
    """A run-wide file of :class:`RunLayout`: ``layout.<name>`` is ``root/<file name>``."""

    def __init__(self, file_name: str, doc: str) -> None:
        self.file_name, self.__doc__ = file_name, doc

    def __get__(self, layout, owner=None) -> str:
        return self if layout is None else os.path.join(layout.root, self.file_name)


@dataclass(frozen=True)
class RunLayout:
    """The paths of one run under ``root`` (nothing is created here)."""

    root: str

    infos = _RunFile('infos.pkl', 'mmdet3d infos of every labelled frame (at the operating '
                     'point).')
    infos_all = _RunFile('infos_all.pkl', 'The same, every box (when an operating point '
                         'thresholds the exports).')
    waymo_pred = _RunFile('waymo_pred.npz', 'The Waymo-style prediction file '
                          '(``tools/analysis_tools/evaluate.py --dump-npz`` layout).')
    manifest = _RunFile('manifest.json', 'The run manifest (settings, provenance, keys, stage '
                        'summaries).')
    errors = _RunFile('errors.json', 'The failed sequences and their messages.')
    quality = _RunFile('quality.txt', 'The all-stages quality table (or why there is none).')
    report_md = _RunFile('report.md', 'The Markdown report.')
    report_html = _RunFile('report.html', 'The self-contained HTML report.')

    def path(self, *parts: str) -> str:
        """``root/<parts>``: a folder or file of the run (``detections``, ``labels``,
        ``report``, ``work``, …)."""
        return os.path.join(self.root, *parts)

    def stage_file(self, folder: str, sequence: str) -> str:
        """``<folder>/<sequence>.npz`` of a per-sequence stage (:data:`STAGE_FOLDERS`)."""
        if folder not in STAGE_FOLDERS + ('train_proposals',):
            raise ValueError(f'RunLayout: no stage folder {folder!r}')
        return self.path(folder, sequence + '.npz')

    def label_sequence(self, sequence: str) -> str:
        """The label sequence's index file."""
        return self.path('labels', sequence, 'sequence.pkl')

    def det3d_samples(self, sequence: str) -> str:
        """The per-frame ``Det3DDataSample`` pickle of a sequence."""
        return self.path('det3d_samples', sequence + '.pkl')

    def refiner_manifest(self) -> str:
        """The track-database manifest the refiner's test loop reads."""
        return self.path('trackdata', 'autolabel_manifest.json')

    def training_manifest(self) -> str:
        """The track-database manifest of the refiner's training data."""
        return self.path('trackdata', 'manifest.json')

    def training(self) -> 'RunLayout':
        """The layout of the training stages (``train_root``)."""
        return RunLayout(self.path('training'))
