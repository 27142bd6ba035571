"""Pure geometry: box conventions, frame transforms, IoU and points-in-boxes.

No registry and no ``nn`` here. Every function accepts numpy arrays or torch tensors (see each
docstring) and returns the same kind. Box layout everywhere: mmdet3d 1.x LiDAR
``(x, y, z_bottom, l, w, h, yaw)``; conversions to centre-z (Waymo) and PandaSet live in
:mod:`.boxes`.
"""
from .boxes import (
                    bev_corners,
                    bottom_to_center,
                    box_corners_3d,
                    box_volume,
                    center_to_bottom,
                    expand_boxes,
                    lidar_to_pandaset,
                    lidar_to_waymo,
                    pandaset_to_lidar,
                    waymo_to_lidar,
                    wrap_yaw,
)
from .clustering import Components, connected_components_bev, radius_pairs_bev
from .iou import IoUParts, bev_iou, giou_3d, iou_3d, iou_parts, near_pairs
from .points_in_boxes import (
                    PointBoxPairs,
                    count_points_in_boxes,
                    point_box_pairs,
                    points_in_boxes_index,
                    points_in_boxes_mask,
)
from .roi_points import RoIPointPairs, gather_roi_points, to_roi_frame
from .transforms import (
                    check_pose,
                    ego_to_world_boxes,
                    ego_to_world_points,
                    invert_pose,
                    pose_yaw,
                    relative_pose,
                    transform_boxes,
                    transform_points,
                    world_to_ego_boxes,
                    world_to_ego_points,
                    yaw_pose,
)

__all__ = ['box_corners_3d', 'Components', 'connected_components_bev', 'radius_pairs_bev',
           'RoIPointPairs', 'gather_roi_points', 'to_roi_frame',
    'bev_corners', 'bottom_to_center', 'box_volume', 'center_to_bottom', 'expand_boxes',
    'lidar_to_pandaset', 'lidar_to_waymo', 'pandaset_to_lidar', 'waymo_to_lidar', 'wrap_yaw',
    'IoUParts', 'bev_iou', 'giou_3d', 'iou_3d', 'iou_parts', 'near_pairs', 'PointBoxPairs',
    'point_box_pairs',
    'count_points_in_boxes',
    'points_in_boxes_index', 'points_in_boxes_mask', 'check_pose', 'ego_to_world_boxes',
    'ego_to_world_points', 'invert_pose', 'pose_yaw', 'relative_pose', 'transform_boxes',
    'transform_points', 'world_to_ego_boxes', 'world_to_ego_points', 'yaw_pose',
]
