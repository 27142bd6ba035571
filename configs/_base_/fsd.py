# FSD, CTRL's offline base detector (docs/design.md "FSD"), on sequences in the project's format
# (synthetic, PandaSet, converted Waymo) with past + future frames. The model numbers are the
# released fsd_waymoD1_1x ones (the module defaults); children state what they change.
# Geometry and the point layout are declared once here; configs/fsd/* inherit this file
# with configs/_base_/default_runtime.py (the runtime shared with the refiner).

# geometry (metres, key frame's ego frame)
point_cloud_range = [-80.0, -80.0, -2.0, 80.0, 80.0, 4.0]      # model range (voxel grid)
data_range = [-74.88, -74.88, -1.999, 74.88, 74.88, 3.999]     # points and GT kept
voxel_size = [0.25, 0.25, 0.2]                                 # segmentation voxels
class_names = ['Car', 'Pedestrian', 'Cyclist']
metainfo = dict(classes=class_names)
# point layout: files hold load_dim float32 columns, the first use_dim are used; with
# neighbour frames a signed time channel (seconds) is appended
load_dim = 6
use_dim = 5                            # x, y, z, intensity, elongation (Waymo)
neighbour_offsets = [-8, -6, -4, -2, 2, 4, 6, 8]   # CTRL: 4 past, 4 future, every 2nd frame
point_channels = use_dim + 1           # + time
tanh_dims = [3, 4]
frame_dropout = 0.2                    # probability of dropping half the neighbours (training)
data_root = 'data/sequences/'
train_root = data_root + 'train'
val_root = data_root + 'val'

model = dict(
    type='FSD',
    data_preprocessor=dict(type='Det3DDataPreprocessor', voxel=False),
    num_classes=len(class_names),
    tanh_dims=tanh_dims,
    downsample=0.05,                   # multi-frame: 5 cm mean down-sampling (FSD 3f)
    backbone=dict(type='TrackSparseUNet', in_channels=point_channels, voxel_size=voxel_size,
                  point_cloud_range=point_cloud_range, out_channels=None,
                  voxel_encoder=dict(type='DynamicScatterVFE', feat_channels=[32, 64]),
                  unet=dict(type='SimpleSparseUNet', sparse_shape=[32, 640, 640])),
    seg_head=dict(type='VoteSegHead', in_channels=64 + 3, hidden_channels=[64, 128]),
    sir=dict(type='SparseInstanceRecognition', point_channels=point_channels,
             in_channels=[point_channels + 79, point_channels + 128, point_channels + 128]),
    cluster_head=dict(type='SparseClusterHead', in_channels=768),
    roi_head=dict(type='GroupCorrectionHead', point_channels=point_channels,
                  feat_channels=128 + 67),
    score_thresholds=[0.3, 0.25, 0.25],
    cluster_voxel_sizes=[[0.3, 0.3, 6.0], [0.05, 0.05, 6.0], [0.2, 0.2, 6.0]],
    cluster_distances=[0.6, 0.1, 0.4])

# Pack3DDetInputs keeps these metainfo keys (sequence_name / frame_idx group predictions back)
meta_keys = ('sample_idx', 'sequence_name', 'frame_idx', 'timestamp', 'ego2global',
             'lidar_path', 'num_pts_feats', 'box_mode_3d', 'box_type_3d', 'pcd_trans',
             'pcd_scale_factor', 'pcd_rotation', 'pcd_rotation_angle', 'pcd_horizontal_flip',
             'pcd_vertical_flip', 'transformation_3d_flow', 'num_neighbour_frames')
train_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim),
    dict(type='LoadNeighbourFrames', load_dim=load_dim, use_dim=use_dim,
         dropout_prob=frame_dropout, dropout_fraction=0.5),
    dict(type='LoadAnnotations3D', with_bbox_3d=True, with_label_3d=True),
    dict(type='RandomFlip3D', sync_2d=False, flip_ratio_bev_horizontal=0.5,
         flip_ratio_bev_vertical=0.5),
    dict(type='GlobalRotScaleTrans', rot_range=[-0.78539816, 0.78539816],
         scale_ratio_range=[0.95, 1.05], translation_std=[0, 0, 0.2]),
    dict(type='PointsRangeFilter', point_cloud_range=data_range),
    dict(type='ObjectRangeFilter', point_cloud_range=data_range),
    dict(type='PointShuffle'),
    dict(type='Pack3DDetInputs', keys=['points', 'gt_bboxes_3d', 'gt_labels_3d'],
         meta_keys=meta_keys),
]
test_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim),
    dict(type='LoadNeighbourFrames', load_dim=load_dim, use_dim=use_dim, dropout_prob=0.0),
    dict(type='PointsRangeFilter', point_cloud_range=data_range),
    dict(type='Pack3DDetInputs', keys=['points'], meta_keys=meta_keys),
]
train_dataloader = dict(
    batch_size=2, num_workers=2, persistent_workers=True,
    sampler=dict(type='DefaultSampler', shuffle=True),
    dataset=dict(type='SequenceFrameDataset', data_root=train_root, pipeline=train_pipeline,
                 metainfo=metainfo, neighbour_offsets=neighbour_offsets, test_mode=False,
                 box_type_3d='LiDAR'))
val_dataloader = dict(
    batch_size=1, num_workers=1, persistent_workers=True, drop_last=False,
    sampler=dict(type='DefaultSampler', shuffle=False),
    dataset=dict(type='SequenceFrameDataset', data_root=val_root, pipeline=test_pipeline,
                 metainfo=metainfo, neighbour_offsets=neighbour_offsets, test_mode=True,
                 box_type_3d='LiDAR'))
test_dataloader = val_dataloader
val_evaluator = dict(type='WaymoStyleMetric', classes=class_names)
test_evaluator = val_evaluator

# schedule (the refiner's pattern): one-cycle AdamW, peak lr 3e-3 after 10 %, wd 0.05 (none on
# norms), grad clip 10; released: 12 epochs of Waymo at 16 samples per step
max_epochs = 12
lr = 3e-3
optim_wrapper = dict(type='OptimWrapper', optimizer=dict(type='AdamW', lr=lr, weight_decay=0.05),
                     paramwise_cfg=dict(custom_keys={'norm': dict(decay_mult=0.0)}),
                     clip_grad=dict(max_norm=10, norm_type=2))
param_scheduler = [dict(type='SafeOneCycleLR', eta_max=lr, pct_start=0.1, div_factor=100.0,
                        final_div_factor=1000.0, by_epoch=True, begin=0, end=max_epochs,
                        convert_to_iter_based=True)]
train_cfg = dict(type='EpochBasedTrainLoop', max_epochs=max_epochs, val_interval=max_epochs)

# FSD's foreground warm-up (top-k, then buffered thresholds) while training; after a test
# run the predictions are tracked (bidirectional immortal tracker, default settings) into
# <work_dir>/tracks/<sequence>.npz
custom_hooks = [dict(type='FSDWarmupHook'), dict(type='BidirectionalTrackingHook')]
