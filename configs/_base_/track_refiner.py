# CTRL track-centric refiner: model, track datasets, schedule. Geometry and data paths are
# declared once here; dataset/model configs inherit this file with default_runtime.py (the
# runtime shared with FSD; one level of _base_).

# geometry (metres): the reference-pose space of whole tracks
point_cloud_range = [-256.0, -256.0, -4.0, 256.0, 256.0, 8.0]
voxel_size = [0.2, 0.2, 0.2]
point_columns = 6  # x, y, z, intensity, extra column, time_enc (track databases)
class_names = ['Car', 'Pedestrian', 'Cyclist']

# data (track databases written by tools/dataset_converters/create_track_data.py)
train_manifest = 'work_dirs/trackdata/train/manifest.json'
val_manifest = 'work_dirs/trackdata/val/manifest.json'
val_seq_root = 'data/synthetic/bench/val'
batch_size = 16
repeat_factors = dict(Cyclist=10)

model = dict(
    type='TrackRefiner',
    backbone=dict(type='TrackSparseUNet', in_channels=point_columns, voxel_size=voxel_size,
                  point_cloud_range=point_cloud_range, base_channels=64,
                  encoder_channels=((64,), (64, 64, 64), (64, 64, 64), (128, 128, 128),
                                    (256, 256, 256)),
                  decoder_channels=((256, 256, 128), (128, 128, 64), (64, 64, 64),
                                    (64, 64, 64), (64, 64, 64)),
                  out_channels=128),
    head=dict(type='TrackRefineHead', channels=128, num_blocks=6, mlp_channels=(512, 512),
              roi_margin=0.5, max_points_per_roi=512, cls_weight=1.0, reg_weight=2.0,
              dropout=0.1))

train_pipeline = [
    dict(type='TrackGlobalRotScaleTrans', rot_range=(-0.78, 0.78), scale_range=(0.95, 1.05),
         z_shift=0.2),
    dict(type='TrackRandomFlip', flip_x=0.5, flip_y=0.5),
    dict(type='TrackProposalJitter', centre=(0.2, 0.2, 0.1), size_lw=(0.8, 1.2),
         size_h=(0.9, 1.1), yaw=0.2),
    dict(type='AssignTrackTargets', assigner=dict(type='TrackCentricAssigner')),
    dict(type='PackTrackInputs'),
]
test_pipeline = [dict(type='PackTrackInputs')]

train_dataloader = dict(
    batch_size=batch_size, num_workers=2, persistent_workers=True,
    # (index, epoch) samples: augmentation seeded per sample and epoch (exact resume)
    sampler=dict(type='EpochSeededSampler', shuffle=True),
    collate_fn=dict(type='collate_tracks'),
    dataset=dict(type='TrackDataset', ann_file=train_manifest, pipeline=train_pipeline,
                 classes=class_names, repeat_factors=repeat_factors,
                 num_point_columns=point_columns))
val_dataloader = dict(
    batch_size=32, num_workers=1, persistent_workers=True, drop_last=False,
    sampler=dict(type='DefaultSampler', shuffle=False),
    collate_fn=dict(type='collate_tracks'),
    dataset=dict(type='TrackDataset', ann_file=val_manifest, pipeline=test_pipeline,
                 classes=class_names, test_mode=True, num_point_columns=point_columns))
test_dataloader = val_dataloader
val_evaluator = dict(type='TrackRefineMetric', seq_root=val_seq_root)
test_evaluator = val_evaluator

# schedule: 24 epochs one-cycle AdamW, lr max 1e-3, weight decay 0.05, grad clip 10
max_epochs = 24
lr = 1e-3
optim_wrapper = dict(type='OptimWrapper', optimizer=dict(type='AdamW', lr=lr, weight_decay=0.05),
                     clip_grad=dict(max_norm=10, norm_type=2))
param_scheduler = [dict(type='SafeOneCycleLR', eta_max=lr, pct_start=0.1, div_factor=100.0,
                        final_div_factor=1000.0, by_epoch=True, begin=0, end=max_epochs,
                        convert_to_iter_based=True)]
train_cfg = dict(type='EpochBasedTrainLoop', max_epochs=max_epochs, val_interval=max_epochs)

# main-process randomness (dropout, …) keyed by the iteration: a resumed run equals an
# uninterrupted one (with the sampler above)
custom_hooks = [dict(type='IterationSeedHook')]
randomness = dict(seed=0)

# Track TTA (tools/test.py CONFIG CKPT --tta): the refiner runs on every view of each track and
# TrackTTAModel merges the views per time step. Default: the paper's double flip (4 views);
# rotations [-2π/3, 0, 2π/3] (3 views) or both (12 views: TestTimeAug takes the product of its
# lists) by putting tta_rotations in the TestTimeAug transforms instead of / after tta_flips.
tta_model = dict(type='TrackTTAModel')
tta_flips = [dict(type='TrackTTAView'), dict(type='TrackTTAView', flip_x=True),
             dict(type='TrackTTAView', flip_y=True),
             dict(type='TrackTTAView', flip_x=True, flip_y=True)]
tta_rotations = [dict(type='TrackTTAView', rotation=-2.0943951023931953),
                 dict(type='TrackTTAView'),
                 dict(type='TrackTTAView', rotation=2.0943951023931953)]
tta_pipeline = [dict(type='TestTimeAug', transforms=[tta_flips, [dict(type='PackTrackInputs')]])]
tta_collate_fn = dict(type='collate_track_views')

# Post-processing of refined tracks (tools/stage_tools/postprocess.py IN --seq-root SEQS --out OUT --config
# THIS_CONFIG [--gt-base]), in order: remove boxes without LiDAR points, then TCO of vehicles
# and cyclists exactly as the paper describes it (preset 'paper': k = 10 neighbours, frames
# with > 60 points, crop height + 1 m, point-to-point ICP with 2 m correspondences, no trust
# region).
postprocess = [
    dict(type='EmptyBoxRemover', min_points=1),
    dict(type='TrackCoherenceOptimizer', preset='paper'),
]
