# The refiner sized for the synthetic bench on 2 CPU cores: smaller channels, 0.4 m voxels,
# <= 4096 points per track and 64 per proposal, and our TrackTemporalContext in the head.
# Training uses the tracks with >= 5 observed proposals plus 30 % of the others (the negatives
# the classifier must learn to reject), 3 epochs (the schedule study is in docs/results.md,
# "Choices on val"). Its proposals are the smoothed + rescored tracks (the main job trains it
# on them through tools/autolabel.py --train-root), so the jitter is a quarter of the paper's,
# and the output score keeps part of the proposal's: s_refined^0.7 * s_proposal^0.3
# (score_fusion; 1.0 = the paper).
_base_ = ['../_base_/default_runtime.py', '../_base_/track_refiner.py']

max_points_per_track = 4096
min_train_observed = 5
low_observed_keep = 0.3
max_epochs = 3
lr = 2e-3
score_fusion = 0.7

model = dict(
    score_fusion=score_fusion,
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
    # a quarter of the paper's jitter on half the proposals: the smoothed proposals are
    # accurate, and larger jitter teaches coarse corrections that make them worse (measured on
    # val: half the paper's jitter, 2 epochs, gave vehicle L2 APH 85.5 from proposals at 87.4)
    dict(type='TrackProposalJitter', centre=(0.05, 0.05, 0.03), size_lw=(0.95, 1.05),
         size_h=(0.97, 1.03), yaw=0.05, prob=0.5),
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
param_scheduler = [dict(type='SafeOneCycleLR', eta_max=lr, pct_start=0.1, div_factor=100.0,
                        final_div_factor=1000.0, by_epoch=True, begin=0, end=max_epochs,
                        convert_to_iter_based=True)]
train_cfg = dict(max_epochs=max_epochs, val_interval=max_epochs)
# Track TTA (tools/test.py ... --tta): the same point subset for every view, then the views
tta_pipeline = [dict(type='TrackPointSample', max_points=max_points_per_track),
                dict(type='TestTimeAug',
                     transforms=[{{_base_.tta_flips}}, [dict(type='PackTrackInputs')]])]
# Post-processing (tools/stage_tools/postprocess.py ... --config THIS_CONFIG): empty-box removal, then TCO
# with the 'sparse' preset (generalized ICP, 0.3 m correspondences, 0.1 m voxels, reference
# gate; ctrl_plugin/postprocess/tco.py): the paper's point-to-point ICP with 2 m
# correspondences moves accurate boxes by the registration's bias on sparse partial views.
postprocess = [
    dict(type='EmptyBoxRemover', min_points=1),
    dict(type='TrackCoherenceOptimizer', preset='sparse'),
]
