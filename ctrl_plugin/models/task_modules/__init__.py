"""Task utilities of the refiner: label assigners (``TASK_UTILS``) and their pure code."""
from .assignment import AssignResult, assign_object_centric, assign_track, soft_target, track_iou
from .foreground_selection import ForegroundSchedule, foreground_schedule, select_foreground
from .instance_grouping import Clusters, group_instances
from .object_centric_assigner import ObjectCentricAssigner
from .roi_sampling import RoIAssignment, assign_rois, sample_rois, soft_cls_target
from .temporal_neighbours import NeighbourPairs, relative_boxes, temporal_neighbours
from .track_centric_assigner import TrackCentricAssigner

__all__ = ['AssignResult', 'assign_object_centric', 'assign_track', 'soft_target', 'track_iou',
           'ObjectCentricAssigner', 'TrackCentricAssigner', 'NeighbourPairs', 'relative_boxes',
           'temporal_neighbours', 'ForegroundSchedule', 'foreground_schedule',
           'select_foreground', 'RoIAssignment', 'assign_rois', 'sample_rois',
           'soft_cls_target', 'Clusters', 'group_instances']
