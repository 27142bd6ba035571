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


@dataclass(frozen=True)
class RunLayout:
    """The paths of one run under ``root`` (nothing is created here)."""

    root: str

    def path(self, *parts: str) -> str:
        """``root/<parts>``."""
        return os.path.join(self.root, *parts)

    def stage_file(self, folder: str, sequence: str) -> str:
        """``<folder>/<sequence>.npz`` of a per-sequence stage (:data:`STAGE_FOLDERS`)."""
        if folder not in STAGE_FOLDERS + ('train_proposals',):
            raise ValueError(f'RunLayout: no stage folder {folder!r}')
        return os.path.join(self.root, folder, sequence + '.npz')

    def folder(self, name: str) -> str:
        """A folder of the run (``detections``, ``labels``, ``report``, …)."""
        return os.path.join(self.root, name)

    def labels(self) -> str:
        """The labelled sequences in the project's format."""
        return self.folder('labels')

    def label_sequence(self, sequence: str) -> str:
        """The label sequence's index file."""
        return os.path.join(self.root, 'labels', sequence, 'sequence.pkl')

    def det3d_samples(self, sequence: str) -> str:
        """The per-frame ``Det3DDataSample`` pickle of a sequence."""
        return os.path.join(self.root, 'det3d_samples', sequence + '.pkl')

    def refiner_manifest(self) -> str:
        """The track-database manifest the refiner's test loop reads."""
        return os.path.join(self.root, 'trackdata', 'autolabel_manifest.json')

    def training_manifest(self) -> str:
        """The track-database manifest of the refiner's training data."""
        return os.path.join(self.root, 'trackdata', 'manifest.json')

    def training(self) -> 'RunLayout':
        """The layout of the training stages (``train_root``)."""
        return RunLayout(os.path.join(self.root, 'training'))

    # run-wide files
    @property
    def infos(self) -> str:
        """Mmdet3d infos of every labelled frame (at the operating point)."""
        return self.path('infos.pkl')

    @property
    def infos_all(self) -> str:
        """The same, every box (when an operating point thresholds the exports)."""
        return self.path('infos_all.pkl')

    @property
    def waymo_pred(self) -> str:
        """The Waymo-style prediction file (``tools/analysis_tools/evaluate.py --dump-npz``
        layout)."""
        return self.path('waymo_pred.npz')

    @property
    def manifest(self) -> str:
        """The run manifest (settings, provenance, keys, stage summaries)."""
        return self.path('manifest.json')

    @property
    def errors(self) -> str:
        """The failed sequences and their messages."""
        return self.path('errors.json')

    @property
    def quality(self) -> str:
        """The all-stages quality table (or why there is none)."""
        return self.path('quality.txt')

    @property
    def report_md(self) -> str:
        """The Markdown report."""
        return self.path('report.md')

    @property
    def report_html(self) -> str:
        """The self-contained HTML report."""
        return self.path('report.html')
