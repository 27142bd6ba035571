"""mmdet3d/mmengine metric adapter over :mod:`ctrl_plugin.evaluation.functional`."""
from typing import Dict, List, Optional
from typing import Sequence as Seq

import numpy as np
from mmdet3d.registry import METRICS
from mmengine.evaluator import BaseMetric
from mmengine.logging import print_log

from ...utils.arrays import to_numpy
from ..functional import CLASSES, EvalSet, evaluate_all


@METRICS.register_module()
class WaymoStyleMetric(BaseMetric):
    """Waymo-style AP/APH (L1/L2, 3D, strict 3D, BEV), inspection and optional MOT metrics.

    Works in any mmdet3d test/val loop whose data samples carry ``pred_instances_3d``
    (``bboxes_3d``, ``scores_3d``, ``labels_3d``) and ``eval_ann_info`` (``gt_bboxes_3d``,
    ``gt_labels_3d``, optionally ``num_lidar_pts`` and ``difficulty``), e.g. with
    :class:`~ctrl_plugin.datasets.SequenceFrameDataset` (``test_mode=True`` keeps GT as
    ``eval_ann_info``). Frames are keyed by the metainfo ``sequence_name`` / ``frame_idx``
    (``sample_idx`` when absent); boxes are compared in the frame's own (ego) frame.

    Args:
        classes: class names in label order (default Car, Pedestrian, Cyclist).
        with_mot: also compute MOT metrics (predictions need ``track_ids`` in
            ``pred_instances_3d``: ints, or strings such as
            :func:`~ctrl_plugin.structures.trackset_to_det3d_samples` gives).
        collect_device: ``'cpu'`` or ``'gpu'`` for gathering across ranks.
        prefix: metric name prefix (default ``'ctrl'``).

    Returns (``compute_metrics``): ``{'Car/L2_3D_APH': …, 'mean/L2_3D_APH': …, …}`` — see
    :meth:`~ctrl_plugin.evaluation.functional.EvaluationReport.flat`.
    """

    default_prefix = 'ctrl'

    def __init__(self, *, classes: Seq[str] = CLASSES, with_mot: bool = False,
                 collect_device: str = 'cpu', prefix: Optional[str] = None) -> None:
        super().__init__(collect_device=collect_device, prefix=prefix)
        self.classes = tuple(classes)
        self.with_mot = with_mot

    def process(self, data_batch: dict, data_samples: Seq[dict]) -> None:
        """Keep each sample's predictions and GT as numpy arrays."""
        for sample in data_samples:
            pred = sample['pred_instances_3d']
            ann = sample.get('eval_ann_info') or {}
            key = (str(sample.get('sequence_name', 'all')),
                   int(sample.get('frame_idx', sample.get('sample_idx', len(self.results)))))
            n_gt = len(to_numpy(ann['gt_labels_3d'])) if 'gt_labels_3d' in ann else 0
            boxes = to_numpy(pred['bboxes_3d'])
            boxes = boxes.reshape(len(boxes), -1)[:, :7] if len(boxes) else np.zeros((0, 7))
            self.results.append(dict(
                key=key, pred_boxes=boxes,
                pred_scores=to_numpy(pred['scores_3d']), pred_labels=to_numpy(pred['labels_3d']),
                pred_tracks=to_numpy(pred['track_ids']) if 'track_ids' in pred else None,
                gt_boxes=to_numpy(ann['gt_bboxes_3d']).reshape(-1, 7) if n_gt else np.zeros((0, 7)),
                gt_labels=to_numpy(ann['gt_labels_3d']) if n_gt else np.zeros(0, np.int64),
                gt_points=to_numpy(ann['num_lidar_pts']) if 'num_lidar_pts' in ann else None,
                gt_difficulty=to_numpy(ann['difficulty']) if 'difficulty' in ann else None))

    def compute_metrics(self, results: List[dict]) -> Dict[str, float]:
        """Evaluate all collected frames; logs the table and returns the flat dict."""
        keys = sorted({r['key'] for r in results})
        fid = {k: i for i, k in enumerate(keys)}
        seqs = {name: i for i, name in enumerate(sorted({k[0] for k in keys}))}
        frame_keys = {i: k for k, i in fid.items()}
        gt = self._eval_set(results, 'gt', fid, seqs, frame_keys)
        pred = self._eval_set(results, 'pred', fid, seqs, frame_keys)
        report = evaluate_all(gt, pred, self.classes, with_mot=self.with_mot)
        print_log('\n' + report.table(f'WaymoStyleMetric over {len(keys)} frames'),
                  logger='current')
        return report.flat()

    @staticmethod
    def _eval_set(results, kind, fid, seqs, frame_keys) -> EvalSet:
        ids = {}
        cols = {n: [] for n in ('frame', 'boxes', 'labels', 'scores', 'tracks', 'points',
                                'difficulty', 'seq')}
        for r in results:
            boxes = r[f'{kind}_boxes']
            n = len(boxes)
            cols['frame'].append(np.full(n, fid[r['key']]))
            cols['seq'].append(np.full(n, seqs[r['key'][0]]))
            cols['boxes'].append(np.asarray(boxes, np.float64).reshape(-1, 7))
            cols['labels'].append(np.asarray(r[f'{kind}_labels'], np.int64))
            if kind == 'pred':
                cols['scores'].append(np.asarray(r['pred_scores'], np.float64))
                tracks = r['pred_tracks']
                if tracks is not None and not np.issubdtype(np.asarray(tracks).dtype,
                                                            np.integer):
                    # string ids (e.g. TrackSet ids): unique ints per (sequence, id)
                    tracks = np.array([ids.setdefault((r['key'][0], str(t)), len(ids))
                                       for t in tracks], np.int64)
                cols['tracks'].append(np.full(n, -1) if tracks is None else tracks)
                cols['points'].append(np.full(n, -1))
                cols['difficulty'].append(np.zeros(n))
            else:
                cols['scores'].append(np.ones(n))
                cols['tracks'].append(np.full(n, -1))
                pts = r['gt_points']
                cols['points'].append(np.full(n, -1) if pts is None else pts)
                diff = r['gt_difficulty']
                if diff is None:
                    pts_arr = np.full(n, -1) if pts is None else np.asarray(pts)
                    diff = np.where((pts_arr >= 0) & (pts_arr <= 5), 2, 1)
                cols['difficulty'].append(diff)
        cat = {k: np.concatenate(v) if v else np.zeros(0) for k, v in cols.items()}
        return EvalSet(cat['frame'].astype(np.int64), cat['boxes'].reshape(-1, 7),
                       cat['labels'].astype(np.int64), cat['scores'].astype(np.float64),
                       cat['tracks'].astype(np.int64), cat['points'].astype(np.int64),
                       cat['difficulty'].astype(np.int64), cat['seq'].astype(np.int64),
                       frame_keys)
