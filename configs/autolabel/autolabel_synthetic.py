# Auto-labelling with models trained on the synthetic bench (the main job, `bash
# tools/run_main.sh`, trains them with `tools/autolabel.py ... --train-root
# data/synthetic/bench/train` when the files below do not exist): simulated detector v2, the
# default tracker, proposals = rescoring + smoothing (the best points-free baseline), the
# synthetic refiner with Track TTA, then the base's post-processing (empty-box removal, TCO
# with the settings chosen on bench val).
_base_ = ['../_base_/autolabel.py']

models = 'work_dirs/main/models'
proposals = dict(rescorer=f'{models}/rescorer.pkl', smoothing_window=5)
refiner = dict(config='configs/synthetic/ctrl_refiner_synthetic.py',
               checkpoint=f'{models}/refiner.pth', tta=True)
