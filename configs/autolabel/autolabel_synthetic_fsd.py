# Auto-labelling from FSD (the paper's base detector) instead of the simulated detector:
# `DETECTOR=fsd bash tools/run_main.sh`. The FSD is configs/fsd/fsd_synthetic_9f.py with the
# key frame only (neighbour_offsets=[]): the 1-frame model scored above the 9-frame one on
# bench val at the 800-step CPU schedule (README "FSD"); drop `cfg_options` for the offline
# 9-frame input. With `--train-root data/synthetic/bench/train` every model below that does
# not exist is trained first, in order: FSD, then (after FSD has detected every train frame)
# the rescorer and the refiner on FSD's tracks of the train split. Proposals, refiner and
# post-processing as configs/autolabel/autolabel_synthetic.py:
_base_ = ['../_base_/autolabel.py']

models = 'work_dirs/main/models_fsd'
key_frame_only = {f'{split}_dataloader.dataset.neighbour_offsets': []
                  for split in ('train', 'val', 'test')}
detector = dict(_delete_=True, type='mmdet3d', config='configs/fsd/fsd_synthetic_9f.py',
                checkpoint=f'{models}/fsd_1f.pth', cfg_options=key_frame_only)
# FSD at this budget writes ~500 boxes per frame (~12 false per real vehicle), and tracking them
# all gives ~57,800 train tracks (the refiner's training would take hours on 2 cores). Detections
# below 0.3 are left out of tracking (ImmortalTracker's own default is 0.5), chosen on two bench
# *train* sequences (benchmarks/bench_tracker_threshold.py, README "FSD"): threshold 0 / 0.2 / 0.3 / 0.5 ->
# 13,381 / 1,347 / 1,075 / 673 tracks; L2 APH of the tracks Car 16.6 / 16.9 / 17.2 / 18.0,
# Cyclist 4.5 / 5.1 / 5.1 / 4.4, cyclist T-FN 7.3 / 9.7 / 10.4 / 21.2 %.
tracker = dict(score_threshold=0.3)
proposals = dict(rescorer=f'{models}/rescorer.pkl', smoothing_window=5)
refiner = dict(config='configs/synthetic/ctrl_refiner_synthetic.py',
               checkpoint=f'{models}/refiner.pth', tta=True)
# Track TTA on, empty-box removal on, automatic TCO off — the choice on bench val: TTA +1.3
# vehicle L2 APH, empty removal +0.55 for pedestrians, automatic TCO -0.57 vehicle L2 APH and
# -1.45 / -0.92 strict L1 AP for vehicles / cyclists (README "Post-processing"), for 10 min
# per 800 frames on 2 cores. The base's list (configs/_base_/autolabel.py) turns TCO back on.
postprocess = [dict(type='EmptyBoxRemover', min_points=1)]
