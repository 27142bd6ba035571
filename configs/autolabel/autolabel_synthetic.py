# Auto-labelling with models trained on the synthetic bench (the main job, `bash
# tools/run_main.sh`, trains them with `tools/autolabel.py ... --train-root
# data/synthetic/bench/train` when the files below do not exist): simulated detector v2, the
# default tracker, proposals = rescoring + smoothing (the best points-free baseline), the
# synthetic refiner with Track TTA, then empty-box removal (below).
_base_ = ['../_base_/autolabel.py']

models = 'work_dirs/main/models'
proposals = dict(rescorer=f'{models}/rescorer.pkl', smoothing_window=5)
refiner = dict(config='configs/synthetic/ctrl_refiner_synthetic.py',
               checkpoint=f'{models}/refiner.pth', tta=True)
# Track TTA on, empty-box removal on, automatic TCO off — the choice on bench val: TTA +1.3
# vehicle L2 APH, empty removal +0.55 for pedestrians, automatic TCO -0.57 vehicle L2 APH and
# -1.45 / -0.92 strict L1 AP for vehicles / cyclists (README "Post-processing"), for 10 min
# per 800 frames on 2 cores. The base's list (configs/_base_/autolabel.py) turns TCO back on.
postprocess = [dict(type='EmptyBoxRemover', min_points=1)]
