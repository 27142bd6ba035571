# FSD on Waymo with CTRL's offline input: the key frame and 8 neighbours (t-8, t-6, ..., t+8),
# moved into the key frame's ego frame with a signed time channel (seconds), frame dropout at
# training (p = 0.2: half the neighbours dropped), none at test. The network is FSD's released
# multi-frame recipe (fsd_waymoD1_1x_3f: 5 cm down-sampling, VFE 32/64, seg head 64/128;
# everything else as fsd_waymoD1_1x), 12 epochs. Data: Waymo infos converted to sequences with
#   python tools/dataset_converters/convert_sequences.py waymo --infos data/waymo/waymo_infos_train.pkl ...
# 8 GPUs: torchrun --nproc_per_node 8 tools/train.py THIS_CONFIG --launcher pytorch
_base_ = ['../_base_/default_runtime.py', '../_base_/fsd.py']

data_root = 'data/waymo_ctrl/sequences/'
train_dataloader = dict(dataset=dict(data_root=data_root + 'train'))
val_dataloader = dict(dataset=dict(data_root=data_root + 'val'))
test_dataloader = val_dataloader
