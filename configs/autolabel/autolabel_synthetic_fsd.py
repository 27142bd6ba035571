# Auto-labelling from FSD (the paper's base detector, 9 frames: past and future) instead of the
# simulated detector: `DETECTOR=fsd bash tools/run_main.sh`. With `--train-root
# data/synthetic/bench/train` every model below that does not exist is trained first, in order:
# FSD (configs/fsd/fsd_synthetic_9f.py, about 66 min on 2 cores), the rescorer and the refiner
# on FSD's tracks of the train split (FSD runs over all ~1,500 train frames first, 1.4 s per
# frame). Everything else as configs/autolabel/autolabel_synthetic.py.
_base_ = ['../_base_/autolabel.py']

models = 'work_dirs/main/models_fsd'
detector = dict(type='mmdet3d', config='configs/fsd/fsd_synthetic_9f.py',
                checkpoint=f'{models}/fsd.pth')
proposals = dict(rescorer=f'{models}/rescorer.pkl', smoothing_window=5)
refiner = dict(config='configs/synthetic/ctrl_refiner_synthetic.py',
               checkpoint=f'{models}/refiner.pth', tta=True)
