# FSD as released (tusen-ai/SST fsd_waymoD1_1x, docs/design.md "FSD"): one frame, x, y, z,
# tanh(intensity), tanh(elongation); 24,309,625 parameters (tests/models/test_fsd.py checks it).
# The reference point of the offline 9-frame config (configs/fsd/fsd_waymo_9f.py).
_base_ = ['../_base_/default_runtime.py', '../_base_/fsd.py']

data_root = 'data/waymo_ctrl/sequences/'
point_channels = 5
model = dict(
    downsample=None,
    backbone=dict(in_channels=point_channels, voxel_encoder=dict(feat_channels=[64, 64])),
    seg_head=dict(hidden_channels=[128, 128]),
    sir=dict(point_channels=point_channels,
             in_channels=[point_channels + 79, point_channels + 128, point_channels + 128]),
    roi_head=dict(point_channels=point_channels))
train_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=6, use_dim=5),
    dict(type='LoadAnnotations3D', with_bbox_3d=True, with_label_3d=True),
    dict(type='RandomFlip3D', sync_2d=False, flip_ratio_bev_horizontal=0.5,
         flip_ratio_bev_vertical=0.5),
    dict(type='GlobalRotScaleTrans', rot_range=[-0.78539816, 0.78539816],
         scale_ratio_range=[0.95, 1.05], translation_std=[0, 0, 0.2]),
    dict(type='PointsRangeFilter', point_cloud_range={{_base_.data_range}}),
    dict(type='ObjectRangeFilter', point_cloud_range={{_base_.data_range}}),
    dict(type='PointShuffle'),
    dict(type='Pack3DDetInputs', keys=['points', 'gt_bboxes_3d', 'gt_labels_3d'],
         meta_keys={{_base_.meta_keys}}),
]
test_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=6, use_dim=5),
    dict(type='PointsRangeFilter', point_cloud_range={{_base_.data_range}}),
    dict(type='Pack3DDetInputs', keys=['points'], meta_keys={{_base_.meta_keys}}),
]
train_dataloader = dict(dataset=dict(data_root=data_root + 'train', pipeline=train_pipeline,
                                     neighbour_offsets=None))
val_dataloader = dict(dataset=dict(data_root=data_root + 'val', pipeline=test_pipeline,
                                   neighbour_offsets=None))
test_dataloader = val_dataloader
