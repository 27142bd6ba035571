# Frames of ctrl_plugin sequences (synthetic, PandaSet, converted Waymo) as mmdet3d samples.
# Geometry and point layout are declared once here; detector configs inherit this file.
custom_imports = dict(imports=['ctrl_plugin'], allow_failed_imports=False)
default_scope = 'mmdet3d'

dataset_type = 'SequenceFrameDataset'
data_root = 'data/sequences/'
class_names = ['Car', 'Pedestrian', 'Cyclist']
metainfo = dict(classes=class_names)
point_cloud_range = [-75.2, -75.2, -2.0, 75.2, 75.2, 4.0]  # metres, ego frame
load_dim = 5  # float32 columns in the point files (x, y, z, intensity, one extra)
use_dim = 4   # x, y, z, intensity
backend_args = None

# Pack3DDetInputs keeps these metainfo keys; sequence_name / frame_idx / timestamp let a
# predict loop group results back into sequences.
meta_keys = ('sample_idx', 'source_sample_idx', 'sequence_name', 'frame_idx', 'timestamp',
             'ego2global', 'lidar_path', 'num_pts_feats', 'box_mode_3d', 'box_type_3d',
             'pcd_trans', 'pcd_scale_factor', 'pcd_rotation', 'pcd_rotation_angle',
             'pcd_horizontal_flip', 'pcd_vertical_flip', 'transformation_3d_flow')

train_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim,
         backend_args=backend_args),
    dict(type='LoadAnnotations3D', with_bbox_3d=True, with_label_3d=True),
    dict(type='RandomFlip3D', sync_2d=False, flip_ratio_bev_horizontal=0.5,
         flip_ratio_bev_vertical=0.5),
    dict(type='GlobalRotScaleTrans', rot_range=[-0.78539816, 0.78539816],
         scale_ratio_range=[0.95, 1.05]),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='PointShuffle'),
    dict(type='Pack3DDetInputs', keys=['points', 'gt_bboxes_3d', 'gt_labels_3d'],
         meta_keys=meta_keys),
]
test_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim,
         backend_args=backend_args),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='Pack3DDetInputs', keys=['points'], meta_keys=meta_keys),
]

train_dataloader = dict(
    batch_size=2, num_workers=2, persistent_workers=True,
    sampler=dict(type='DefaultSampler', shuffle=True),
    dataset=dict(type=dataset_type, data_root=data_root, pipeline=train_pipeline,
                 metainfo=metainfo, test_mode=False, box_type_3d='LiDAR',
                 backend_args=backend_args))
val_dataloader = dict(
    batch_size=1, num_workers=1, persistent_workers=True, drop_last=False,
    sampler=dict(type='DefaultSampler', shuffle=False),
    dataset=dict(type=dataset_type, data_root=data_root, pipeline=test_pipeline,
                 metainfo=metainfo, test_mode=True, box_type_3d='LiDAR',
                 backend_args=backend_args))
test_dataloader = val_dataloader
val_evaluator = dict(type='WaymoStyleMetric')
test_evaluator = val_evaluator
