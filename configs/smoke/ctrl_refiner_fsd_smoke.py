# Smoke config: the smoke refiner whose backbone is FSD's voxel backbone (DynamicScatterVFE +
# SimpleSparseUNet, the shapes of configs/smoke/fsd_smoke.py), started from an FSD smoke
# checkpoint: --cfg-options model.backbone.init_cfg.checkpoint=PATH (the test suite does).
# The backbone reads 5 track columns x, y, z, intensity, time_enc (FSD smoke's 4 + time).
_base_ = ['../_base_/default_runtime.py', '../_base_/track_refiner.py']

fsd_checkpoint = 'work_dirs/fsd_smoke/epoch_1.pth'
feature_columns = [0, 1, 2, 3, 5]
max_epochs = 1
model = dict(
    feature_columns=feature_columns,
    backbone=dict(in_channels=len(feature_columns),
                  point_cloud_range=[-64.0, -64.0, -4.0, 64.0, 64.0, 8.0],
                  voxel_size=[0.4, 0.4, 0.4], out_channels=8,
                  voxel_encoder=dict(type='DynamicScatterVFE', feat_channels=[8, 8]),
                  unet=dict(type='SimpleSparseUNet', base_channels=8,
                            encoder_channels=[[8], [16, 16]], encoder_paddings=[[1], [1, 1]],
                            decoder_channels=[[16, 16, 8], [8, 8, 8]],
                            decoder_paddings=[[1, 1], [1, 1]]),
                  init_cfg=dict(type='Pretrained', checkpoint=fsd_checkpoint,
                                prefix='backbone.')),
    head=dict(channels=16, num_blocks=2, mlp_channels=(16,), max_points_per_roi=64,
              dropout=0.0, track_context=dict(type='TrackTemporalContext', channels=8, window=2)))
train_dataloader = dict(batch_size=2, num_workers=0, persistent_workers=False,
                        dataset=dict(repeat_factors=dict()))
val_dataloader = dict(batch_size=2, num_workers=0, persistent_workers=False)
test_dataloader = val_dataloader
param_scheduler = [dict(type='SafeOneCycleLR', eta_max=1e-3, pct_start=0.1, div_factor=100.0,
                        final_div_factor=1000.0, by_epoch=True, begin=0, end=max_epochs,
                        convert_to_iter_based=True)]
train_cfg = dict(max_epochs=max_epochs, val_interval=max_epochs)
default_hooks = dict(logger=dict(interval=1))
