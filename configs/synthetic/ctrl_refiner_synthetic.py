# The refiner sized for the synthetic bench on 2 CPU cores (the main job trains it in about
# 10 min, see README): smaller channels, 0.4 m voxels, <= 4096 points per track and 64 per
# proposal, and our TrackTemporalContext in the head. Training uses the tracks with >= 5
# observed proposals plus 30 % of the others (mostly born from one false positive: the
# negatives the classifier must learn to reject), 2 epochs.
_base_ = ['../_base_/track_refiner.py']

max_points_per_track = 4096
min_train_observed = 5
low_observed_keep = 0.3
max_epochs = 2
lr = 2e-3

model = dict(
    backbone=dict(voxel_size=[0.4, 0.4, 0.4], base_channels=16,
                  encoder_channels=((16,), (32, 32), (64, 64)),
                  decoder_channels=((64, 64, 32), (32, 32, 32), (32, 32, 32)), out_channels=32),
    head=dict(channels=64, num_blocks=6, mlp_channels=(128, 128), max_points_per_roi=64,
              track_context=dict(type='TrackTemporalContext', channels=64, window=8)))

train_pipeline = [
    dict(type='TrackPointSample', max_points=max_points_per_track),
    dict(type='TrackGlobalRotScaleTrans', rot_range=(-0.78, 0.78), scale_range=(0.95, 1.05),
         z_shift=0.2),
    dict(type='TrackRandomFlip', flip_x=0.5, flip_y=0.5),
    # half the paper's jitter on half the proposals: with a short CPU schedule the paper's
    # (every proposal, up to 0.2 l) teaches coarse corrections only, and the refined boxes end
    # up worse than the tracker's (measured, see README)
    dict(type='TrackProposalJitter', centre=(0.1, 0.1, 0.05), size_lw=(0.9, 1.1),
         size_h=(0.95, 1.05), yaw=0.1, prob=0.5),
    dict(type='AssignTrackTargets', assigner=dict(type='TrackCentricAssigner')),
    dict(type='PackTrackInputs'),
]
test_pipeline = [dict(type='TrackPointSample', max_points=max_points_per_track),
                 dict(type='PackTrackInputs')]
train_dataloader = dict(batch_size=8, num_workers=1,
                        dataset=dict(pipeline=train_pipeline, min_observed=min_train_observed,
                                     low_observed_keep=low_observed_keep, cache_size=8,
                                     repeat_factors=dict(Cyclist=2)))
val_dataloader = dict(batch_size=16, dataset=dict(pipeline=test_pipeline))
test_dataloader = val_dataloader
optim_wrapper = dict(optimizer=dict(lr=lr))
param_scheduler = [dict(type='OneCycleLR', eta_max=lr, pct_start=0.1, div_factor=100.0,
                        final_div_factor=1000.0, by_epoch=True, begin=0, end=max_epochs,
                        convert_to_iter_based=True)]
train_cfg = dict(max_epochs=max_epochs, val_interval=max_epochs)
