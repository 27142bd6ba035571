# What the refiner and FSD configs share: plugin import, scope, the runtime and default hooks
# (logging every 10 iterations, a checkpoint every epoch, the last 2 kept), environment and
# loop types. Model configs list it beside their own base:
#   _base_ = ['../_base_/default_runtime.py', '../_base_/track_refiner.py']  (or fsd.py)
custom_imports = dict(imports=['ctrl_plugin'], allow_failed_imports=False)
default_scope = 'mmdet3d'

val_cfg = dict(type='ValLoop')
test_cfg = dict(type='TestLoop')
default_hooks = dict(timer=dict(type='IterTimerHook'),
                     logger=dict(type='LoggerHook', interval=10),
                     param_scheduler=dict(type='ParamSchedulerHook'),
                     checkpoint=dict(type='CheckpointHook', interval=1, max_keep_ckpts=2),
                     sampler_seed=dict(type='DistSamplerSeedHook'))
env_cfg = dict(cudnn_benchmark=False, mp_cfg=dict(mp_start_method='fork', opencv_num_threads=0),
               dist_cfg=dict(backend='nccl'))
log_processor = dict(type='LogProcessor', window_size=10, by_epoch=True)
log_level = 'INFO'
load_from = None
resume = False
