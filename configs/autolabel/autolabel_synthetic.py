# Auto-labelling with models trained on the synthetic bench (the main job, `bash
# tools/run_main.sh`, trains them with `tools/autolabel.py ... --train-root
# data/synthetic/bench/train` when the files below do not exist): simulated detector v3 (the
# base's default), the default tracker, proposals = rescoring + smoothing (the best
# points-free baseline), the synthetic refiner with Track TTA, then empty-box removal (below).
_base_ = ['../_base_/autolabel.py']

models = 'work_dirs/main/models'
proposals = dict(rescorer=f'{models}/rescorer.pkl', smoothing_window=5)
refiner = dict(config='configs/synthetic/ctrl_refiner_synthetic.py',
               checkpoint=f'{models}/refiner.pth', tta=True)
# Track TTA on, empty-box removal on, automatic TCO off: the choices made on bench val
# (docs/results.md, "Choices on val"; automatic TCO moves the accurate vehicle boxes by the
# registration's bias). The base's list (configs/_base_/autolabel.py) turns TCO back on.
postprocess = [dict(type='EmptyBoxRemover', min_points=1)]
# labels at an operating point: the main job labels bench val first, which chooses the
# per-class thresholds (best MOTA) and writes them beside the models; test and PandaSet 002
# read them
export = dict(operating_point=f'{models}/operating_point.json')
