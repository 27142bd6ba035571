"""TrackDataset: one item is one whole track (MIMO sample) from a track database manifest.

The manifest (written by ``tools/dataset_converters/create_track_data.py``) is a JSON file
``{"split": ..., "sequences": [{"name": ..., "file": "<seq>.npz", "tracks": T}, ...],
"meta": {...}}``; files are relative to the manifest's directory. An item (before the
pipeline) is a dict, everything in the track's reference pose (ego frame of its first frame):

==================  ==========================================================================
``points``          ``(P, C)`` float32: point columns + ``time_enc`` (last, 0.01 × frame_idx)
``point_frame``     ``(P,)`` int frame index of each point
``proposals``       ``(F, 7)`` LiDAR boxes, ``proposal_frame (F,)``, ``proposal_scores (F,)``,
                    ``proposal_source (F,)``
``label``           class index; ``track_id``, ``sequence_name``, ``ref_pose (4, 4)``
``gt_boxes`` …      (training) ``gt_boxes (G, 7)``, ``gt_frame``, ``gt_labels``, ``gt_track``
==================  ==========================================================================
"""
import os
import random
from collections import OrderedDict
from typing import Dict, List, Optional
from typing import Sequence as Seq

import numpy as np
from mmdet3d.registry import DATASETS
from mmengine.dataset import BaseDataset
from mmengine.registry import DefaultScope

from ..structures import DEFAULT_CLASSES
from ..track_database import TrackDatabase, read_manifest

CLASSES = DEFAULT_CLASSES


@DATASETS.register_module()
class TrackDataset(BaseDataset):
    """Tracks of a track-database manifest as samples.

    Args:
        ann_file: the manifest JSON (absolute, or relative to ``data_root``).
        pipeline: transforms (``TRANSFORMS``).
        data_root: prefix of ``ann_file``.
        classes: class names to keep (default all three).
        test_mode: no GT needed (GT arrays are not attached even when present).
        max_length: split tracks longer than this many proposals into pieces (None: whole
            tracks, the paper's default).
        repeat_factors: ``{class name: k}`` repeat tracks of a class k times (paper:
            ``{'Cyclist': 10}``), training only.
        skip_empty: drop tracks without any point.
        min_observed: in training, drop tracks with fewer observed (detector-matched)
            proposals than this (0: keep all) — tracks born from one false positive have a
            single observation. Ignored in ``test_mode``: at inference every track is refined
            (a dropped track would be a lost label).
        low_observed_keep: fraction of the tracks below ``min_observed`` kept anyway
            (training only, drawn once with ``sample_seed``): they are the refiner's
            negatives — at test time every track is refined, false-positive-born ones included.
        sample_seed: seed of that draw.
        cache_size: open database files kept in memory per worker.
        aug_seed: with :class:`EpochSeededSampler` (indices ``(index, epoch)``), the random
            augmentation of a sample is seeded from ``(aug_seed, epoch, index)`` — a resumed
            run draws what an uninterrupted one draws; a bare index leaves the generators as
            they are (mmdet3d's behaviour).
        num_point_columns: point columns the model expects (its backbone's ``in_channels``);
            every database of the manifest must have that many (checked when the dataset is
            built, naming the file), None: not checked.
    """

    METAINFO = dict(classes=CLASSES)

    def __init__(self, *, ann_file: str, pipeline: Optional[list] = None,
                 data_root: str = '', classes: Seq[str] = CLASSES, test_mode: bool = False,
                 max_length: Optional[int] = None,
                 repeat_factors: Optional[Dict[str, int]] = None, skip_empty: bool = False,
                 min_observed: int = 0, low_observed_keep: float = 0.0, sample_seed: int = 0,
                 cache_size: int = 4, aug_seed: int = 0,
                 num_point_columns: Optional[int] = None, **kwargs) -> None:
        unknown = [c for c in classes if c not in CLASSES]
        if unknown:
            raise ValueError(f'TrackDataset: classes: unknown class name(s) {unknown}; the '
                             f'classes are {list(CLASSES)}')
        self.keep_classes = [CLASSES.index(c) for c in classes]
        self.max_length = max_length
        self.repeat_factors = dict(repeat_factors or {})
        unknown = [c for c in self.repeat_factors if c not in CLASSES]
        if unknown:
            raise ValueError(f'TrackDataset: repeat_factors: unknown class name(s) {unknown}; '
                             f'the classes are {list(CLASSES)}')
        bad = {c: k for c, k in self.repeat_factors.items()
               if not isinstance(k, int) or isinstance(k, bool) or k < 1}
        if bad:
            raise ValueError(f'TrackDataset: repeat_factors: repeat counts must be integers '
                             f'>= 1, got {bad}')
        self.num_point_columns = num_point_columns
        self.aug_seed = int(aug_seed)
        self.skip_empty = skip_empty
        self.min_observed = min_observed
        if not 0.0 <= low_observed_keep <= 1.0:
            raise ValueError(f'TrackDataset: low_observed_keep must be in [0, 1], got '
                             f'{low_observed_keep}')
        self.low_observed_keep, self.sample_seed = float(low_observed_keep), int(sample_seed)
        self.cache_size = cache_size
        self._cache: 'OrderedDict[str, TrackDatabase]' = OrderedDict()
        scope = None if DefaultScope.get_current_instance() else 'mmdet3d'
        with DefaultScope.overwrite_default_scope(scope):
            super().__init__(ann_file=ann_file, data_root=data_root, pipeline=pipeline or [],
                             test_mode=test_mode, metainfo=dict(classes=tuple(classes)),
                             **kwargs)

    def load_data_list(self) -> List[dict]:
        """One entry per (track, piece), repeated per class in training."""
        try:
            manifest = read_manifest(self.ann_file)
        except (FileNotFoundError, ValueError) as err:
            raise type(err)(f'TrackDataset: {err}') from err
        root = os.path.dirname(os.path.abspath(self.ann_file))
        out = []
        rng = np.random.default_rng(self.sample_seed)
        for item in manifest['sequences']:
            path = os.path.join(root, item['file'])
            db = TrackDatabase(path)
            cols = db.meta.get('num_point_columns')
            if self.num_point_columns is not None and cols != self.num_point_columns:
                raise ValueError(f'TrackDataset: track database {path}: points have {cols} '
                                 f'columns {db.meta.get("point_columns")}, the model expects '
                                 f'num_point_columns={self.num_point_columns} (a database '
                                 'built from sequences with other point columns?)')
            summary = db.summary()
            for k, (label, frames, points, observed) in enumerate(zip(
                    summary['label'], summary['frames'], summary['points'],
                    summary['observed'])):
                if int(label) not in self.keep_classes or (self.skip_empty and points == 0):
                    continue
                if not self.test_mode and observed < self.min_observed and not (
                        rng.random() < self.low_observed_keep):
                    continue
                pieces = [(0, int(frames))]
                if self.max_length and frames > self.max_length:
                    pieces = [(s, min(s + self.max_length, int(frames)))
                              for s in range(0, int(frames), self.max_length)]
                repeat = 1 if self.test_mode else int(self.repeat_factors.get(
                    CLASSES[int(label)], 1))
                for piece in pieces:
                    out.extend([dict(db=path, track=k, label=int(label), piece=piece,
                                     sequence_name=item['name'])] * repeat)
        if not out:
            raise ValueError(f'TrackDataset: no track of classes '
                             f'{[CLASSES[c] for c in self.keep_classes]} in {self.ann_file} '
                             f'(after min_observed={self.min_observed}, '
                             f'skip_empty={self.skip_empty})')
        return out

    def _database(self, path: str) -> TrackDatabase:
        db = self._cache.get(path)
        if db is None:
            db = TrackDatabase(path)
            self._cache[path] = db
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(path)
        return db

    def __getitem__(self, idx):
        """Sample ``idx``; ``(idx, epoch)`` (from :class:`EpochSeededSampler`) first seeds
        NumPy's and Python's generators from ``(aug_seed, epoch, idx)``."""
        if isinstance(idx, tuple):
            idx, epoch = idx
            seed = int(np.random.SeedSequence([self.aug_seed, int(epoch), int(idx)])
                       .generate_state(1)[0])
            np.random.seed(seed)
            random.seed(seed)
        return super().__getitem__(idx)

    def entry(self, idx: int) -> dict:
        """Entry ``idx`` as listed, without reading its database: ``db``, ``track``,
        ``label``, ``piece`` (first, end proposal) and ``sequence_name``."""
        return super().get_data_info(idx)

    def get_data_info(self, idx: int) -> dict:
        """The raw sample of entry ``idx`` (see module doc)."""
        entry = self.entry(idx)
        rec = self._database(entry['db']).record(entry['track'])
        s, e = entry['piece']
        frames = rec.proposal_frame[s:e]
        keep = (rec.point_frame >= frames[0]) & (rec.point_frame <= frames[-1]) if len(
            frames) else np.zeros(len(rec.point_frame), bool)
        info = dict(sample_idx=idx, sequence_name=rec.sequence_name, track_id=rec.track_id,
                    label=rec.label, ref_pose=rec.ref_pose,
                    points=rec.points[keep], point_frame=rec.point_frame[keep],
                    proposals=rec.proposals[s:e].copy(), proposal_frame=frames,
                    proposal_scores=rec.proposal_scores[s:e],
                    proposal_source=rec.proposal_source[s:e],
                    point_columns=rec.meta.get('point_columns'))
        if not self.test_mode and rec.gt_boxes is not None:
            info.update(gt_boxes=rec.gt_boxes, gt_frame=rec.gt_frame,
                        gt_labels=rec.gt_labels, gt_track=rec.gt_track)
        return info
