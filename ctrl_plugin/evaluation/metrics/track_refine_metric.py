"""Metric over refined tracks (the TrackRefiner's predict output) against GT sequences."""
import os
from collections import defaultdict
from typing import Dict, List, Optional
from typing import Sequence as Seq

import numpy as np
from mmdet3d.registry import METRICS
from mmengine.evaluator import BaseMetric
from mmengine.logging import print_log

from ...sequences import list_sequences, read_sequence
from ...structures import Track, TrackSet
from ...utils.arrays import to_numpy
from ..functional import CLASSES, evaluate_all, gt_eval_set, trackset_eval_set


@METRICS.register_module()
class TrackRefineMetric(BaseMetric):
    """Waymo-style AP/APH, inspection and MOT metrics of refined tracks.

    Each prediction is one track (or a piece of one, with ``max_length``): refined boxes in
    the world frame (``boxes_world``), ``scores``, ``frames``, ``track_id``, ``label``,
    ``sequence_name``. Pieces of one track are merged; each sequence's tracks become a
    :class:`~ctrl_plugin.structures.TrackSet` and is scored against the GT of **every**
    sequence in ``seq_root`` (a sequence whose objects were all missed still counts; GT is
    only read here, never by the model).

    Args:
        seq_root: directory of the GT sequences.
        classes: class names in label order.
        with_mot: also compute MOT metrics.
        out_dir: when set, the refined TrackSets are written there (``<sequence>.npz``).
        prefix: metric name prefix (default ``'refine'``).
        sequences: names of the sequences of ``seq_root`` to write and score (default: all).
        write_only: only write the TrackSets, score nothing (e.g. unlabelled sequences;
            returns no metrics).
    """

    default_prefix = 'refine'

    def __init__(self, *, seq_root: str, classes: Seq[str] = CLASSES, with_mot: bool = True,
                 out_dir: Optional[str] = None, collect_device: str = 'cpu',
                 prefix: Optional[str] = None, sequences: Optional[Seq[str]] = None,
                 write_only: bool = False) -> None:
        super().__init__(collect_device=collect_device, prefix=prefix)
        self.seq_root, self.classes = seq_root, tuple(classes)
        self.with_mot, self.out_dir = with_mot, out_dir
        self.sequences = None if sequences is None else sorted(str(n) for n in sequences)
        self.write_only = bool(write_only)

    def process(self, data_batch, data_samples: Seq) -> None:
        """Keep each refined track: the refiner's per-track ``Det3DDataSample`` (or its
        ``to_dict()``, as mmengine's Evaluator passes it)."""
        for res in data_samples:
            if hasattr(res, 'to_dict'):
                res = res.to_dict()
            inst = res.get('pred_instances_3d') or {}
            world = inst.get('boxes_world')
            if world is None or not len(world):
                continue
            frames = to_numpy(inst['frame_idx']).astype(np.int64)
            source = inst.get('source')
            self.results.append(dict(sequence_name=res['sequence_name'],
                                     track_id=str(res['track_id']), label=int(res['label']),
                                     frames=frames, boxes_world=np.asarray(world, np.float64),
                                     scores=to_numpy(inst['scores_3d']).astype(np.float64),
                                     source=np.zeros(len(frames), np.int8) if source is None
                                     else to_numpy(source).astype(np.int8)))

    def compute_metrics(self, results: List[dict]) -> Dict[str, float]:
        """Merge pieces, build TrackSets, evaluate; logs the table."""
        tracks = defaultdict(lambda: defaultdict(list))
        labels = {}
        for r in results:
            key = (r['sequence_name'], r['track_id'])
            labels[key] = r['label']
            source = r.get('source', np.zeros(len(r['frames']), np.int8))
            for f, b, s, src in zip(r['frames'], r['boxes_world'], r['scores'], source):
                tracks[key]['rows'].append((int(f), b, float(s), int(src)))
        by_seq = defaultdict(list)
        for (seq, tid), data in tracks.items():
            rows = sorted({row[0]: row for row in data['rows']}.values(), key=lambda x: x[0])
            by_seq[seq].append(Track(tid, labels[(seq, tid)], [r[0] for r in rows],
                                     np.stack([r[1] for r in rows]), [r[2] for r in rows],
                                     np.array([r[3] for r in rows], np.int8)))
        # every GT sequence of the split counts, also those without any refined track
        if self.sequences is not None:
            extra = sorted(set(by_seq) - set(self.sequences))
            if extra:
                raise ValueError(f'TrackRefineMetric: refined tracks of sequence {extra[0]!r}, '
                                 f'which is not in `sequences`')
            names = self.sequences
        else:
            names = sorted(set(list_sequences(self.seq_root)) | set(by_seq))
        sequences = [read_sequence(os.path.join(self.seq_root, name)) for name in names]
        tracksets = [TrackSet(s.name, by_seq.get(s.name, []), len(s)) for s in sequences]
        if self.out_dir:
            os.makedirs(self.out_dir, exist_ok=True)
            for ts in tracksets:
                ts.save(os.path.join(self.out_dir, f'{ts.sequence_name}.npz'))
        if self.write_only:
            return {}
        report = evaluate_all(gt_eval_set(sequences), trackset_eval_set(sequences, tracksets),
                              self.classes, with_mot=self.with_mot)
        print_log('\n' + report.table(f'refined tracks ({len(sequences)} sequences)'),
                  logger='current')
        return report.flat()
