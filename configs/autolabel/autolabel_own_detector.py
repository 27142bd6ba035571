# Label your own sequences (no GT needed) with your own mmdet3d detector: its config and
# checkpoint below, or on the command line with
#   --cfg-options detector.config=MY_CONFIG.py detector.checkpoint=MY_CHECKPOINT.pth
# The detector runs in mmengine's test loop over the sequences' frames; its test pipeline
# must pack sequence_name and frame_idx (or lidar_path) into the samples' metainfo, as
# configs/_base_/datasets/sequence_frames_3class.py does. No refiner: the labels are the
# tracker's output smoothed over 5 frames (a refiner must be trained on tracks of the same
# detector: give --train-root with labelled sequences and a refiner checkpoint path).
_base_ = ['../_base_/autolabel.py']

detector = dict(_delete_=True, type='mmdet3d',
                config='path/to/your_detector_config.py',
                checkpoint='path/to/your_detector.pth')
proposals = dict(rescorer=None, smoothing_window=5)
refiner = dict(config=None)
# empty-box removal only (TCO needs a refined track to anchor on)
postprocess = [dict(type='EmptyBoxRemover', min_points=1)]
