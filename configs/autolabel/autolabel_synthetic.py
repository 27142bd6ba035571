# Auto-labelling with the models the main job trains on the synthetic bench
# (`bash tools/run_main.sh`): simulated detector v2, the default tracker, proposals =
# rescoring + smoothing (the main job's `smoothed_rescored`), the synthetic refiner with
# Track TTA, empty-box removal and TCO with the settings chosen on bench val
# (configs/synthetic/ctrl_refiner_synthetic.py).
_base_ = ['../_base_/autolabel.py']

work = 'work_dirs/main/waymo_offline_v2_smoothed_rescored'
proposals = dict(rescorer=f'{work}/rescorer.pkl', smoothing_window=5)
refiner = dict(config='configs/synthetic/ctrl_refiner_synthetic.py',
               checkpoint=f'{work}/refiner/epoch_3.pth', tta=True)
postprocess = [
    dict(type='EmptyBoxRemover', min_points=1),
    dict(type='TrackCoherenceOptimizer', classes=['Car', 'Cyclist'], k=10, min_points=60,
         height_margin=1.0, icp='generalized', max_correspondence=0.3, voxel_size=0.1,
         reference_gate=True),
]
