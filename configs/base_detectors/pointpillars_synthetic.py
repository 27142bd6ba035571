# PointPillars from mmdet3d's model zoo (its Waymo 3-class config, inherited as shipped in the
# installed mmdet3d) as a base detector on sequences in the project's format. It changes only
# what our data and 2 CPU cores need: the dataset (SequenceFrameDataset over our sequences,
# the point layout x, y, z, intensity), coarser pillars, no GT-sampling database, a short
# schedule, our evaluator. Our ego frame has the ground near z = 0 like Waymo's vehicle frame,
# so the zoo's anchor heights and sizes stay.
#   python tools/train.py configs/base_detectors/pointpillars_synthetic.py \
#       --work-dir work_dirs/pointpillars
#   python tools/autolabel.py configs/autolabel/autolabel_own_detector.py --seq-root SEQS \
#       --out OUT --cfg-options detector.config=configs/base_detectors/pointpillars_synthetic.py \
#       detector.checkpoint=work_dirs/pointpillars/epoch_1.pth
_base_ = ['mmdet3d::pointpillars/pointpillars_hv_secfpn_sbn-all_16xb2-2x_waymoD5-3d-3class.py']
custom_imports = dict(imports=['ctrl_plugin'], allow_failed_imports=False)
default_scope = 'mmdet3d'

# geometry (metres, ego frame): the zoo's range; pillars of 0.48 m instead of 0.32 m (0.44 of
# the BEV cells: the pillar and first-block cost on CPU). The head keeps one anchor position
# per pillar (0.48 m apart): pedestrians (0.9 x 0.8 m anchors) need that spacing to reach the
# zoo's 0.3 minimum IoU of a positive anchor.
point_cloud_range = [-74.88, -74.88, -2.0, 74.88, 74.88, 4.0]
voxel_size = [0.48, 0.48, 6.0]
bev_cells = 312  # range / voxel size; divisible by 8, the backbone's largest stride
class_names = ['Car', 'Pedestrian', 'Cyclist']
metainfo = dict(classes=class_names)
load_dim = 5  # float32 columns of the point files (x, y, z, intensity, one extra)
use_dim = 4   # x, y, z, intensity
data_root = 'data/synthetic/bench/train/'
val_root = 'data/synthetic/bench/val/'
max_epochs = 1

# The network right-sized for 2 CPU cores (the zoo's: strides 1, 2, 2; 64 / 128 / 256
# channels; a 384-channel head; 4.8 M parameters): the first block at stride 2 and half the
# channels (1.7 M parameters, a third of the step time), the neck upsampling back to the
# pillar grid so the head and its anchors are the zoo's.
model = dict(
    data_preprocessor=dict(voxel_layer=dict(point_cloud_range=point_cloud_range,
                                            voxel_size=voxel_size, max_voxels=(16000, 16000))),
    pts_voxel_encoder=dict(in_channels=use_dim, voxel_size=voxel_size,
                           point_cloud_range=point_cloud_range),
    pts_middle_encoder=dict(output_shape=[bev_cells, bev_cells]),
    pts_backbone=dict(layer_strides=[2, 2, 2], out_channels=[32, 64, 128]),
    pts_neck=dict(in_channels=[32, 64, 128], upsample_strides=[2, 4, 8],
                  out_channels=[64, 64, 64]),
    pts_bbox_head=dict(in_channels=192, feat_channels=192))

meta_keys = ('sample_idx', 'sequence_name', 'frame_idx', 'timestamp', 'ego2global',
             'lidar_path', 'num_pts_feats', 'box_mode_3d', 'box_type_3d', 'pcd_trans',
             'pcd_scale_factor', 'pcd_rotation', 'pcd_rotation_angle', 'pcd_horizontal_flip',
             'pcd_vertical_flip', 'transformation_3d_flow')
train_pipeline = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim),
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
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=load_dim, use_dim=use_dim),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='Pack3DDetInputs', keys=['points'], meta_keys=meta_keys),
]
train_dataloader = dict(
    _delete_=True, batch_size=2, num_workers=1, persistent_workers=True,
    sampler=dict(type='DefaultSampler', shuffle=True),
    dataset=dict(type='SequenceFrameDataset', data_root=data_root, pipeline=train_pipeline,
                 metainfo=metainfo, test_mode=False, box_type_3d='LiDAR', frame_interval=2))
val_dataloader = dict(
    _delete_=True, batch_size=1, num_workers=1, persistent_workers=True, drop_last=False,
    sampler=dict(type='DefaultSampler', shuffle=False),
    dataset=dict(type='SequenceFrameDataset', data_root=val_root, pipeline=test_pipeline,
                 metainfo=metainfo, test_mode=True, box_type_3d='LiDAR', frame_interval=4))
test_dataloader = val_dataloader
val_evaluator = dict(_delete_=True, type='WaymoStyleMetric')
test_evaluator = val_evaluator

# schedule for 2 cores: 1 epoch of every 2nd train frame (400 steps of 2 frames), one-cycle
# AdamW (the zoo: 24 epochs of every 5th Waymo frame on 16 GPUs). Seeds: --cfg-options
# randomness.seed=N; a checkpoint every 100 steps (a learning curve): --cfg-options
# default_hooks.checkpoint.by_epoch=False default_hooks.checkpoint.interval=100.
lr = 3e-3
optim_wrapper = dict(optimizer=dict(lr=lr))
param_scheduler = [dict(type='SafeOneCycleLR', eta_max=lr, pct_start=0.1,
                        div_factor=100.0, final_div_factor=1000.0, by_epoch=True, begin=0,
                        end=max_epochs, convert_to_iter_based=True)]
train_cfg = dict(max_epochs=max_epochs, val_interval=max_epochs)
default_hooks = dict(logger=dict(type='LoggerHook', interval=25))
randomness = dict(seed=0)
