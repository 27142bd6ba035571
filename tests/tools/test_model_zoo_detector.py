"""A detector of mmdet3d's own model zoo, by config inheritance (PointPillars,
configs/base_detectors/pointpillars_synthetic.py): trains with tools/train.py on our sequences
on CPU, tests with tools/test.py, and is the base detector of the auto-labeller."""
from pathlib import Path

import numpy as np

from ctrl_plugin.sequences import write_sequence
from tests.conftest import make_frames, train_then_test

REPO = Path(__file__).resolve().parents[2]
POINTPILLARS = str(REPO / 'configs' / 'base_detectors' / 'pointpillars_synthetic.py')


def test_pointpillars_from_the_model_zoo_trains_tests_and_labels(tmp_path):
    from mmengine.config import Config
    cfg = Config.fromfile(POINTPILLARS)
    assert cfg.model.type == 'MVXFasterRCNN'  # the zoo's model, inherited
    root = tmp_path / 'seqs'
    write_sequence(root, 'tiny', make_frames(4),
                   dict(source='test', point_columns=['x', 'y', 'z', 'intensity', 't']))
    work = tmp_path / 'pp'
    opts = [f'{k}_dataloader.dataset.data_root={root}' for k in ('train', 'val', 'test')]
    opts += ['train_dataloader.num_workers=0', 'train_dataloader.persistent_workers=False',
             'val_dataloader.num_workers=0', 'val_dataloader.persistent_workers=False',
             'test_dataloader.num_workers=0', 'test_dataloader.persistent_workers=False',
             'train_dataloader.dataset.frame_interval=1', 'train_cfg.max_epochs=1',
             'val_dataloader.dataset.frame_interval=1', 'test_dataloader.dataset.frame_interval=1']
    ckpt, _ = train_then_test(POINTPILLARS, work, opts)

    from ctrl_plugin.apis import AutoLabeler
    from ctrl_plugin.structures import SequenceDetections
    label_cfg = dict(custom_imports=dict(imports=['ctrl_plugin']),
                     detector=dict(type='mmdet3d', config=POINTPILLARS, checkpoint=str(ckpt),
                                   cfg_options={'test_dataloader.num_workers': 0,
                                                'test_dataloader.persistent_workers': False}),
                     tracker=dict(type='BidirectionalImmortalTracker'),
                     proposals=dict(smoothing_window=5), refiner=dict(config=None),
                     postprocess=[], report=dict(max_sequences=1, bev_frames=1, shapes=1))
    res = AutoLabeler(label_cfg).run(str(root), str(tmp_path / 'labels'))
    assert not res.errors and res.stages['detector'].run == 1
    dets = SequenceDetections.load(tmp_path / 'labels' / 'detections' / 'tiny.npz')
    assert len(dets) == 4 and all(np.isfinite(f.bboxes_3d).all() for f in dets.frames)
