"""One call that runs every metric, a table for people and a flat dict for machines."""
import json
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple
from typing import Sequence as Seq

import numpy as np

from .detection import (
    CLASSES,
    DEFAULT_IOU,
    STRICT_IOU,
    DetectionResult,
    class_pairs,
    evaluate_detection,
)
from .eval_set import EvalSet
from .inspection import InspectionResult, evaluate_inspection
from .mot import MOTResult, evaluate_mot


@dataclass
class EvaluationReport:
    """Everything the evaluation computes for one prediction set.

    Attributes:
        det_3d: 3D IoU, thresholds vehicle 0.7 / others 0.5.
        det_3d_strict: 3D IoU, the paper's strict 0.8 / 0.6 / 0.6.
        det_bev: BEV IoU, default thresholds.
        inspection: T-FN / H-FP / H-TP per class.
        mot: MOT metrics per class, when the predictions carry track ids.
    """

    det_3d: DetectionResult
    det_3d_strict: DetectionResult
    det_bev: DetectionResult
    inspection: Dict[str, InspectionResult]
    mot: Optional[Dict[str, MOTResult]] = None
    classes: Seq[str] = field(default_factory=lambda: CLASSES)

    def flat(self) -> Dict[str, float]:
        """``{'Car/L2_3D_APH': …, …}``: every number, keyed ``class/metric`` (NaN where a
        class has no GT; :func:`json_safe` turns those into ``None`` for JSON)."""
        out = {}
        for c in self.classes:
            for lv in (1, 2):
                out[f'{c}/L{lv}_3D_AP'] = self.det_3d.ap[(c, lv)]
                out[f'{c}/L{lv}_3D_APH'] = self.det_3d.aph[(c, lv)]
                out[f'{c}/L{lv}_BEV_AP'] = self.det_bev.ap[(c, lv)]
                out[f'{c}/L{lv}_3D_AP_strict'] = self.det_3d_strict.ap[(c, lv)]
            if c in self.inspection:
                ins = self.inspection[c]
                out[f'{c}/T-FN_%'] = ins.t_fn_pct
                out[f'{c}/H-FP_%'] = ins.h_fp_pct
                out[f'{c}/H-TP_%'] = ins.h_tp_pct
            if self.mot and c in self.mot:
                m = self.mot[c]
                out[f'{c}/MOTA'] = m.mota
                out[f'{c}/MOTP'] = m.motp
                out[f'{c}/mismatch_%'] = 100.0 * m.mismatch_ratio
                out[f'{c}/IDS'] = m.mismatches
                out[f'{c}/flicker_%'] = m.flicker_pct
        for lv in (1, 2):
            out[f'mean/L{lv}_3D_APH'] = self.det_3d.mean('aph', lv)
        return {k: float(v) for k, v in out.items()}

    def table(self, title: str = '') -> str:
        """Classes as rows, metrics as columns (AP/APH in %, like the paper)."""
        cols = ['L1 AP', 'L1 APH', 'L2 AP', 'L2 APH', 'L2 BEV', 'L2 strict', 'T-FN%',
                'H-FP%', 'H-TP%'] + (['MOTA', 'IDS', 'flicker%'] if self.mot else [])
        head = f'{"class":<11}' + ''.join(f'{c:>10}' for c in cols) + f'{"#GT L2":>9}'
        lines = ([title] if title else []) + [head, '-' * len(head)]
        for c in self.classes:
            vals = [self.det_3d.ap[(c, 1)], self.det_3d.aph[(c, 1)], self.det_3d.ap[(c, 2)],
                    self.det_3d.aph[(c, 2)], self.det_bev.ap[(c, 2)],
                    self.det_3d_strict.ap[(c, 2)]]
            vals = [100 * v for v in vals]
            ins = self.inspection.get(c)
            vals += [ins.t_fn_pct, ins.h_fp_pct, ins.h_tp_pct] if ins else [np.nan] * 3
            row = f'{c:<11}' + ''.join(f'{v:>10.2f}' for v in vals)
            if self.mot:
                m = self.mot.get(c)
                row += (f'{100 * m.mota:>10.2f}{m.mismatches:>10d}{m.flicker_pct:>10.2f}'
                        if m else f'{"nan":>10}{"-":>10}{"nan":>10}')
            lines.append(row + f'{self.det_3d.num_gt[(c, 2)]:>9d}')
        lines.append(f'{"mean":<11}{"":>10}{100 * self.det_3d.mean("aph", 1):>10.2f}{"":>10}'
                     f'{100 * self.det_3d.mean("aph", 2):>10.2f}')
        return '\n'.join(lines)


def evaluate_all(gt: EvalSet, pred: EvalSet, classes: Seq[str] = CLASSES,
                 with_mot: Optional[bool] = None,
                 mot_rules: str = 'waymo') -> EvaluationReport:
    """Detection (3D, strict 3D, BEV), inspection and — when ``pred`` has track ids
    (``with_mot=None``: all ``≥ 0``) — MOT metrics.

    ``mot_rules`` defaults to the official semantics; ``'motmetrics'`` is py-motmetrics'
    mismatch rule, the cross-check reference (:func:`~.mot.evaluate_mot`)."""
    if with_mot is None:
        with_mot = len(pred) > 0 and bool((pred.track_ids >= 0).all())
    pairs = {label: class_pairs(gt, pred, label) for label in range(len(classes))}
    return EvaluationReport(
        det_3d=evaluate_detection(gt, pred, '3d', DEFAULT_IOU, classes, pairs=pairs),
        det_3d_strict=evaluate_detection(gt, pred, '3d', STRICT_IOU, classes, pairs=pairs),
        det_bev=evaluate_detection(gt, pred, 'bev', DEFAULT_IOU, classes, pairs=pairs),
        inspection=evaluate_inspection(gt, pred, classes, pairs=pairs),
        mot=evaluate_mot(gt, pred, classes=classes, pairs=pairs, rules=mot_rules)
        if with_mot else None,
        classes=tuple(classes))


def load_stage_metrics(specs: Seq[str], option: str = '--stage') -> List[Tuple[str, dict]]:
    """``[(name, flat metrics)]`` from ``NAME=path/to/metrics.json`` specs (the JSONs of
    ``tools/analysis_tools/evaluate.py --json``); ``SystemExit`` naming ``option`` for a malformed
    spec or a
    missing file."""
    stages = []
    for spec in specs:
        name, sep, path = spec.partition('=')
        if not sep or not name or not path:
            raise SystemExit(f'{option} {spec!r}: expected NAME=path/to/metrics.json')
        if not os.path.isfile(path):
            raise SystemExit(f'{option} {name}: {path} does not exist (run '
                             f'tools/analysis_tools/evaluate.py --json {path} first)')
        with open(path) as fh:
            stages.append((name, json.load(fh)))
    return stages


def json_safe(flat: Dict[str, float]) -> Dict[str, Optional[float]]:
    """``flat`` with NaN / inf replaced by ``None`` (valid JSON: ``null``)."""
    return {k: (float(v) if np.isfinite(v) else None) for k, v in flat.items()}


#: columns of :func:`stage_table`: (header, flat metric key without the class prefix)
STAGE_COLUMNS = (('L1 AP', 'L1_3D_AP'), ('L1 APH', 'L1_3D_APH'), ('L2 AP', 'L2_3D_AP'),
                 ('L2 APH', 'L2_3D_APH'), ('L2 strict', 'L2_3D_AP_strict'), ('T-FN%', 'T-FN_%'),
                 ('H-FP%', 'H-FP_%'), ('H-TP%', 'H-TP_%'), ('MOTA', 'MOTA'), ('IDS', 'IDS'),
                 ('flicker%', 'flicker_%'))
#: flat keys that are counts (printed as integers, not scaled)
COUNT_KEYS = ('IDS',)


def stage_table(stages: Seq, reference: Optional[str] = None, title: str = '',
                classes: Seq[str] = CLASSES) -> str:
    """One text table comparing pipeline stages, per class.

    ``stages``: ``[(name, flat metrics)]`` in pipeline order, the flat dicts of
    :meth:`EvaluationReport.flat` (fractions in [0, 1], except the ``*_%`` inspection keys,
    already percentages); everything is printed in percent, ``n/a`` where a stage lacks a
    metric. With ``reference`` (a stage name), a last column gives the L2 APH difference to it.
    """
    ref = dict(stages).get(reference) if reference else None
    width = max(len(n) for n, _ in stages) + 2
    head = f'{"class":<12}{"stage":<{width}}' + ''.join(f'{c:>10}' for c, _ in STAGE_COLUMNS)
    if ref is not None:
        head += f'{"ΔL2 APH":>10}'
    lines = [title, head, '-' * len(head)]
    for cls in classes:
        for name, metrics in stages:
            row = f'{cls:<12}{name:<{width}}'
            for _, key in STAGE_COLUMNS:
                v = metrics.get(f'{cls}/{key}')
                v = None if v is None or not np.isfinite(v) else v
                scale = 1.0 if key.endswith('_%') else 100.0
                if v is not None and key in COUNT_KEYS:
                    row += f'{int(round(v)):>10d}'
                    continue
                row += f'{"n/a":>10}' if v is None else f'{scale * v:>10.2f}'
            if ref is not None:
                a, b = metrics.get(f'{cls}/L2_3D_APH'), ref.get(f'{cls}/L2_3D_APH')
                row += f'{"n/a":>10}' if a is None or b is None else f'{100 * (a - b):>+10.2f}'
            lines.append(row)
        lines.append('')
    return '\n'.join(lines)
