# Smoke config: a tiny refiner, one epoch, no workers; the test suite runs
# train -> checkpoint -> test -> metrics with it on a tiny track database.
_base_ = ['../_base_/default_runtime.py', '../_base_/track_refiner.py']

max_epochs = 1
model = dict(
    backbone=dict(point_cloud_range=[-64.0, -64.0, -4.0, 64.0, 64.0, 8.0],
                  voxel_size=[0.4, 0.4, 0.4], base_channels=8,
                  encoder_channels=((8,), (16, 16)), decoder_channels=((16, 16, 16), (8, 8, 8)),
                  out_channels=8),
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
