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
from .eval_set import EvalSet, frame_index, gt_eval_set, prediction_eval_set, trackset_eval_set
from .matching import CutoffMatches, match_all_cutoffs

__all__ = ['CLASSES', 'DEFAULT_CUTOFFS', 'DEFAULT_IOU', 'STRICT_IOU', 'DetectionResult',
           'average_precision', 'evaluate_detection', 'heading_weight', 'EvalSet',
           'frame_index', 'gt_eval_set', 'prediction_eval_set', 'trackset_eval_set',
           'CutoffMatches', 'match_all_cutoffs']
