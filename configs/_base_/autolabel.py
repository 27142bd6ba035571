# Auto-labelling defaults (ctrl_plugin.apis.AutoLabeler; tools/autolabel.py). Each stage is
# named here; a config in configs/autolabel/ overrides what differs (one _base_ level).
custom_imports = dict(imports=['ctrl_plugin'], allow_failed_imports=False)
class_names = ['Car', 'Pedestrian', 'Cyclist']

# base detections: type 'simulated' (the calibrated simulated detector; needs GT),
# 'directory' (path: a directory of <sequence>.npz detection files) or 'results'
# (path: an mmdet3d DumpResults pickle of any detector's test run)
detector = dict(type='simulated', preset='waymo_offline_v3', seed=0)
# the bidirectional immortal tracker (TASK_UTILS; defaults: OFFLINE_SETTINGS, ours)
tracker = dict(type='BidirectionalImmortalTracker')
# the refiner's proposals: rescoring model (tools/stage_tools/rescore_tracks.py fit) and temporal
# smoothing window (boxes); both None: the tracks themselves
proposals = dict(rescorer=None, smoothing_window=None)
# track databases (tools/dataset_converters/create_track_data.py options): crop growth (m), points per proposal
track_data = dict(extra_width=2.0, max_points=1024, seed=0)
# refiner: an mmdet3d config + checkpoint (TrackRefiner), Track TTA on or off, optional
# cfg_options for its config, optional classes (the classes that take the refiner's boxes;
# the others keep their proposals); config None: no refiner, the labels are the proposals
refiner = dict(config=None, checkpoint=None, tta=False)
# post-processing steps in order (TASK_UTILS): empty-box removal, TCO with the 'sparse' preset
# (ours, for sparse LiDAR shapes; 'paper' is exactly the paper's procedure)
postprocess = [
    dict(type='EmptyBoxRemover', min_points=1),
    dict(type='TrackCoherenceOptimizer', preset='sparse'),
]
# exports: operating_point None (every box), or a JSON file of per-class score thresholds:
# read when it exists, chosen (best MOTA of the labels per class) and written by a run whose
# sequences have GT otherwise; the full set stays in final/ and infos_all.pkl
export = dict(operating_point=None)
# the report: sequences pictured, BEV frames per sequence, vehicle tracks in the shapes plot
report = dict(max_sequences=4, bev_frames=1, shapes=3)
