# FSD on the synthetic bench with one earlier sweep (2 frames: the key frame and t-0.2 s),
# sized for 2 CPU cores (about an hour on both; docs/usage.md, "FSD"). The network and the
# point reductions are those of configs/fsd/fsd_synthetic_9f.py, whose header says what each
# reduction replaces in the released recipe and why; they are restated here because configs
# keep one _base_ level, and tests/test_configs.py keeps the two equal. This config differs in:
# * input: the key frame and the sweep 2 frames (0.2 s) before it, moved into the key frame's
#   ego frame with the signed time channel. The earlier sweep is what shows which way a
#   walking pedestrian or a cyclist faces: the world's pedestrian looks the same from the front
#   and from the back, so one frame cannot tell its heading (docs/results.md, "One earlier
#   sweep for the pedestrians' heading");
# * schedule: the same 1,600 steps of 2 frames over every 2nd bench train frame (4 passes),
#   written as an iteration loop (the one-cycle rate over max_iters, checkpoints every
#   quarter), so that a shorter or longer schedule is one number.
# Train: OMP_NUM_THREADS=2 python tools/train.py configs/fsd/fsd_synthetic_2f.py --work-dir W
_base_ = ['../_base_/default_runtime.py', '../_base_/fsd.py']

data_root = 'data/synthetic/bench/'
train_root = data_root + 'train'
val_root = data_root + 'val'
load_dim = 5
use_dim = 4                            # x, y, z, intensity
neighbour_offsets = [-2]               # frames: one earlier sweep, 0.2 s before the key frame
point_channels = use_dim + 1           # + time
voxel_size = [0.4, 0.4, 0.3]
max_iters = 1600                       # training steps of batch_size frames
frame_interval = 2                     # every 2nd training frame
lr = 3e-3

model = dict(
    tanh_dims=[3],
    downsample=0.2,
    backbone=dict(in_channels=point_channels, voxel_size=voxel_size,
                  voxel_encoder=dict(feat_channels=[16, 32]),
                  unet=dict(sparse_shape=None, base_channels=16,
                            encoder_channels=[[16], [32, 32], [32, 32], [64, 64], [64, 64]],
                            encoder_paddings=[[1], [1, 1], [1, 1], [[0, 1, 1], 1], [1, 1]],
                            decoder_channels=[[64, 64, 64], [64, 64, 32], [32, 32, 32],
                                              [32, 32, 16], [16, 16, 16]],
                            decoder_paddings=[[1, 1]] * 5)),
    seg_head=dict(in_channels=16 + 3, hidden_channels=[32, 64]),
    sir=dict(point_channels=point_channels, channels=64,
             in_channels=[point_channels + 3 + 9 + 19, point_channels + 64,
                          point_channels + 64]),
    cluster_head=dict(in_channels=3 * 2 * 64, shared_channels=[256, 256], head_channels=64),
    roi_head=dict(point_channels=point_channels, feat_channels=64 + 19, channels=64, blocks=3,
                  hidden=[128, 128]),
    train_cfg=dict(enable_after=200, buffer_iters=300, num_rois=128))

train_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim),
    # no frame dropout: the multi-frame rule drops half the neighbours (4 of 8), and half of
    # one neighbour rounds to none
    dict(type='LoadNeighbourFrames', load_dim=load_dim, use_dim=use_dim, dropout_prob=0.0),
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
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim),
    dict(type='LoadNeighbourFrames', load_dim=load_dim, use_dim=use_dim, dropout_prob=0.0),
    dict(type='PointsRangeFilter', point_cloud_range={{_base_.data_range}}),
    dict(type='Pack3DDetInputs', keys=['points'], meta_keys={{_base_.meta_keys}}),
]
train_dataloader = dict(batch_size=2, num_workers=1,
                        dataset=dict(data_root=train_root, pipeline=train_pipeline,
                                     neighbour_offsets=neighbour_offsets,
                                     frame_interval=frame_interval))
# validation on every 4th val frame (the detector table; tracking runs on every frame)
val_dataloader = dict(num_workers=1, dataset=dict(data_root=val_root, pipeline=test_pipeline,
                                                  neighbour_offsets=neighbour_offsets,
                                                  frame_interval=4))
# testing (tools/test.py, then tracking by the hook of the base config) on every frame
test_dataloader = dict(num_workers=1, dataset=dict(data_root=val_root, pipeline=test_pipeline,
                                                   neighbour_offsets=neighbour_offsets,
                                                   frame_interval=1))
param_scheduler = [dict(type='SafeOneCycleLR', eta_max=lr, pct_start=0.1, div_factor=100.0,
                        final_div_factor=1000.0, by_epoch=False, begin=0, end=max_iters)]
# validation once, after the last step
train_cfg = dict(_delete_=True, type='IterBasedTrainLoop', max_iters=max_iters,
                 val_interval=max_iters)
# a checkpoint every quarter of the schedule (iter_400.pth ... iter_1600.pth), all kept
default_hooks = dict(checkpoint=dict(by_epoch=False, interval=max_iters // 4, max_keep_ckpts=4))
log_processor = dict(by_epoch=False)
optim_wrapper = dict(optimizer=dict(lr=lr))

# A fixed seed, so that a training repeats its data order and initial weights; on two CPU
# threads runs still drift apart from the first steps (configs/fsd/fsd_synthetic_9f.py).
# Another: --cfg-options randomness.seed=N.
randomness = dict(seed=0)
