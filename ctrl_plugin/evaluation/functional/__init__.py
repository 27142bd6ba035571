"""Pure metric code (no registry): eval sets, matching, AP/APH, MOT, inspection, export."""
from .detection import (
                        CLASSES,
                        DEFAULT_CUTOFFS,
                        DEFAULT_IOU,
                        STRICT_IOU,
                        DetectionResult,
                        average_precision,
                        evaluate_detection,
                        heading_weight,
)
from .eval_set import (
                        EvalSet,
                        detections_eval_set,
                        frame_index,
                        gt_eval_set,
                        prediction_eval_set,
                        trackset_eval_set,
)
from .export import export_npz, load_npz
from .inspection import InspectionResult, evaluate_inspection
from .matching import CutoffMatches, match_all_cutoffs
from .mot import MOTResult, evaluate_mot
from .report import (
    STAGE_COLUMNS,
    EvaluationReport,
    evaluate_all,
    json_safe,
    load_stage_metrics,
    stage_table,
)

__all__ = ['CLASSES', 'DEFAULT_CUTOFFS', 'DEFAULT_IOU', 'STRICT_IOU', 'DetectionResult',
           'average_precision', 'evaluate_detection', 'heading_weight', 'EvalSet',
           'detections_eval_set',
           'frame_index', 'gt_eval_set', 'prediction_eval_set', 'trackset_eval_set',
           'CutoffMatches', 'match_all_cutoffs', 'export_npz', 'load_npz', 'InspectionResult',
           'evaluate_inspection', 'MOTResult', 'evaluate_mot', 'EvaluationReport',
           'evaluate_all', 'json_safe', 'load_stage_metrics', 'STAGE_COLUMNS', 'stage_table']
