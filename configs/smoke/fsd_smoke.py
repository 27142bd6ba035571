# Smoke config: a tiny FSD (2-stage UNet, 8-16 channels, 3 frames: t-1, t, t+1), one epoch,
# no workers; the test suite trains -> checkpoints -> tests it end to end on a tiny sequence
# (data_root is set by the test) and starts a refiner from its checkpoint
# (configs/smoke/ctrl_refiner_fsd_smoke.py).
_base_ = ['../_base_/default_runtime.py', '../_base_/fsd.py']

point_cloud_range = [-48.0, -48.0, -2.0, 48.0, 48.0, 4.0]
data_range = point_cloud_range
voxel_size = [0.4, 0.4, 0.3]
load_dim = 5
use_dim = 4                           # x, y, z, intensity
point_channels = use_dim + 1          # + time
neighbour_offsets = [-1, 1]
max_epochs = 1

model = dict(
    tanh_dims=[3],
    downsample=None,
    backbone=dict(in_channels=point_channels, voxel_size=voxel_size,
                  point_cloud_range=point_cloud_range,
                  voxel_encoder=dict(feat_channels=[8, 8]),
                  unet=dict(sparse_shape=None, base_channels=8,
                            encoder_channels=[[8], [16, 16]], encoder_paddings=[[1], [1, 1]],
                            decoder_channels=[[16, 16, 8], [8, 8, 8]],
                            decoder_paddings=[[1, 1], [1, 1]])),
    seg_head=dict(in_channels=8 + 3, hidden_channels=[16]),
    sir=dict(point_channels=point_channels, channels=16,
             in_channels=[point_channels + 3 + 9 + 11, point_channels + 16,
                          point_channels + 16]),
    cluster_head=dict(in_channels=3 * 2 * 16, shared_channels=[32], head_channels=16),
    roi_head=dict(point_channels=point_channels, feat_channels=16 + 11, channels=16, blocks=2,
                  hidden=[16], dropout=0.0),
    train_cfg=dict(enable_after=1, buffer_iters=1, topk=[64, 16, 16], num_rois=32))

train_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim),
    dict(type='LoadNeighbourFrames', load_dim=load_dim, use_dim=use_dim, dropout_prob=0.5,
         dropout_fraction=0.5, seed=0),
    dict(type='LoadAnnotations3D', with_bbox_3d=True, with_label_3d=True),
    dict(type='PointsRangeFilter', point_cloud_range=data_range),
    dict(type='Pack3DDetInputs', keys=['points', 'gt_bboxes_3d', 'gt_labels_3d'],
         meta_keys={{_base_.meta_keys}}),
]
test_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim),
    dict(type='LoadNeighbourFrames', load_dim=load_dim, use_dim=use_dim, dropout_prob=0.0),
    dict(type='PointsRangeFilter', point_cloud_range=data_range),
    dict(type='Pack3DDetInputs', keys=['points'], meta_keys={{_base_.meta_keys}}),
]
train_dataloader = dict(batch_size=2, num_workers=0, persistent_workers=False,
                        dataset=dict(pipeline=train_pipeline,
                                     neighbour_offsets=neighbour_offsets))
val_dataloader = dict(num_workers=0, persistent_workers=False,
                      dataset=dict(pipeline=test_pipeline, neighbour_offsets=neighbour_offsets))
test_dataloader = val_dataloader
param_scheduler = [dict(type='SafeOneCycleLR', eta_max=1e-3, pct_start=0.1, div_factor=100.0,
                        final_div_factor=1000.0, by_epoch=True, begin=0, end=max_epochs,
                        convert_to_iter_based=True)]
train_cfg = dict(max_epochs=max_epochs, val_interval=max_epochs)
default_hooks = dict(logger=dict(interval=1))
