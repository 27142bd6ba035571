# Auto-labelling from a learned base detector of mmdet3d's model zoo instead of the simulated
# detector: `DETECTOR=learned bash tools/run_main.sh`. The detector is PointPillars inherited
# from mmdet3d's Waymo config (configs/base_detectors/pointpillars_synthetic.py, right-sized
# for 2 CPU cores). With `--train-root data/synthetic/bench/train` every model below that does
# not exist is trained first, in order: PointPillars, then (after it has detected every train
# frame) the rescorer and the refiner on its tracks of the train split. Proposals, refiner and
# post-processing as configs/autolabel/autolabel_synthetic.py:
_base_ = ['../_base_/autolabel.py']

models = 'work_dirs/main/models_learned'
detector = dict(_delete_=True, type='mmdet3d',
                config='configs/base_detectors/pointpillars_synthetic.py',
                checkpoint=f'{models}/pointpillars.pth')
# PointPillars keeps up to 500 boxes per frame above a 0.1 score; detections below the
# tracker's threshold are left out of tracking. 0.4 is chosen for PointPillars on two bench
# train sequences with benchmarks/bench_tracker_threshold.py (its targets: at most 15 % of the
# tracks of threshold 0, no class's L2 APH down by more than 0.5); at 0.3 there are 16 %.
tracker = dict(score_threshold=0.4)
proposals = dict(rescorer=f'{models}/rescorer.pkl', smoothing_window=5)
refiner = dict(config='configs/synthetic/ctrl_refiner_synthetic.py',
               checkpoint=f'{models}/refiner.pth', tta=True)
# Track TTA on, empty-box removal on, automatic TCO off, as configs/autolabel/
# autolabel_synthetic.py. The base's list (configs/_base_/autolabel.py) turns TCO back on.
postprocess = [dict(type='EmptyBoxRemover', min_points=1)]
