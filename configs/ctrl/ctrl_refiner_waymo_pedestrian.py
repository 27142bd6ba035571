# CTRL refiner, Waymo pedestrian (paper settings: ±256 m, 0.2 m voxels, official channels,
# 24 epochs one-cycle AdamW lr 1e-3, 16 tracks per GPU, whole tracks; 8 GPUs in the paper:
# torchrun --nproc_per_node 8 tools/train.py THIS_CONFIG --launcher pytorch).
# Track databases: tools/dataset_converters/create_track_data.py on the converted Waymo sequences and their
# tracker output (tools/dataset_converters/convert_sequences.py waymo ..., tools/stage_tools/track.py ...).
_base_ = ['../_base_/default_runtime.py', '../_base_/track_refiner.py']

class_names = ['Pedestrian']
data_root = 'data/waymo_ctrl/'
train_manifest = data_root + 'trackdata/train/manifest.json'
val_manifest = data_root + 'trackdata/val/manifest.json'
val_seq_root = data_root + 'sequences/val'
# Waymo track databases: x, y, z, intensity, elongation, mask_index, time_enc (7 columns);
# the backbone reads 6 of them, intensity and elongation squashed by tanh (as FSD does)
point_columns = 7  # columns of a Waymo track database
waymo_feature_columns = [0, 1, 2, 3, 4, 6]

model = dict(feature_columns=waymo_feature_columns, tanh_columns=[3, 4],
             backbone=dict(in_channels=len(waymo_feature_columns)))

train_dataloader = dict(dataset=dict(ann_file=train_manifest, classes=class_names,
                                     num_point_columns=point_columns,
                                     repeat_factors=dict()))
val_dataloader = dict(dataset=dict(ann_file=val_manifest, classes=class_names,
                                   num_point_columns=point_columns))
test_dataloader = val_dataloader
val_evaluator = dict(seq_root=val_seq_root)
test_evaluator = val_evaluator
