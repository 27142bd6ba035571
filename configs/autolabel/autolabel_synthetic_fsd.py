# Auto-labelling from FSD (the paper's base detector) instead of the simulated detector:
# `DETECTOR=fsd bash tools/run_main.sh`. The FSD is configs/fsd/fsd_synthetic_2f.py: the key
# frame and one earlier sweep (t-0.2 s), 1,600 steps, the input val chose over one frame and
# nine frames at this CPU schedule (docs/results.md, "Base detector: FSD"). With
# `--train-root data/synthetic/bench/train` every model below that does not exist is trained
# first, in order: FSD, then (after FSD has detected every train frame) the rescorer and the
# refiner on FSD's tracks of the train split.
# Proposals and refiner as configs/autolabel/autolabel_synthetic.py:
_base_ = ['../_base_/autolabel.py']

models = 'work_dirs/main/models_fsd'
detector = dict(_delete_=True, type='mmdet3d',
                config='configs/fsd/fsd_synthetic_2f.py',
                checkpoint=f'{models}/fsd_2f.pth')
# FSD trained on 2 CPU cores writes hundreds of low-scored boxes per frame; tracking them all
# would make the refiner's training data ten times larger. Detections below 0.3 are left out
# of tracking (ImmortalTracker's own default is 0.5), chosen on bench train sequences with
# benchmarks/bench_tracker_threshold.py (docs/results.md, "Base detector").
tracker = dict(score_threshold=0.3)
proposals = dict(rescorer=f'{models}/rescorer.pkl', smoothing_window=5)
# The refiner's boxes for pedestrians and cyclists; cars keep their proposals, whose boxes
# from this FSD the refiner does not improve (val chose: docs/results.md, "The chain from
# the 2-frame model").
refiner = dict(config='configs/synthetic/ctrl_refiner_synthetic.py',
               checkpoint=f'{models}/refiner.pth', tta=True, classes=['Pedestrian', 'Cyclist'])
# Track TTA on, empty-box removal on, automatic TCO off, as configs/autolabel/
# autolabel_synthetic.py (the base's list, configs/_base_/autolabel.py, turns TCO back on).
# Then pedestrians and cyclists point the way their tracks travel over a second: the earlier
# sweep shows FSD which way a walking pedestrian or a cyclist goes over 0.2 s, a track over
# many frames, and a standing pedestrian's front no frame shows. Cars keep their headings
# (their proposals'), which point the right way far more often (val chose these classes,
# first for the 1-frame FSD and again for this one: docs/results.md, "Headings from motion"
# and "The chain from the 2-frame model"; the cyclist step changes nothing there, and costs
# nothing).
# Pedestrians with turn_axis: a moving box lying across its travel is turned a quarter with
# length and width swapped (same footprint): FSD cannot tell a near-square pedestrian box's
# axis either. Cyclists without: their boxes are long, so one across its travel has a wrong
# footprint that a turn would keep while making the box wider than long.
postprocess = [dict(type='EmptyBoxRemover', min_points=1),
               dict(type='HeadingFromMotion', classes=['Pedestrian'], turn_axis=True),
               dict(type='HeadingFromMotion', classes=['Cyclist'])]
