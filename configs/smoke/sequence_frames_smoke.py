# Smoke config: the sequence-frame dataset on whatever is under data_root, no workers.
_base_ = ['../_base_/datasets/sequence_frames_3class.py']

train_dataloader = dict(batch_size=1, num_workers=0, persistent_workers=False)
val_dataloader = dict(num_workers=0, persistent_workers=False)
test_dataloader = val_dataloader
