"""FSD's smoke config end to end through the mmdet3d-style CLIs (train → checkpoint → test on a
tiny sequence with past and future frames), an FSD checkpoint starting a refiner's backbone,
and FSD as the base detector of the auto-labelling chain."""
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS
from mmengine.config import Config
from mmengine.registry import init_default_scope

from ctrl_plugin.sequences import write_sequence
from tests.conftest import load_tool, make_frames, train_then_test

REPO = Path(__file__).resolve().parents[2]
FSD_SMOKE = str(REPO / 'configs' / 'smoke' / 'fsd_smoke.py')
REFINER_FROM_FSD = str(REPO / 'configs' / 'smoke' / 'ctrl_refiner_fsd_smoke.py')


def test_fsd_train_test_and_checkpoint_sharing(tmp_path):
    root = tmp_path / 'seqs'
    write_sequence(root, 'tiny', make_frames(6),
                   dict(source='test', point_columns=['x', 'y', 'z', 'intensity', 't']))
    work = tmp_path / 'fsd'
    opts = [f'{k}_dataloader.dataset.data_root={root}' for k in ('train', 'val', 'test')]
    ckpt, _ = train_then_test(FSD_SMOKE, work, opts)
    from ctrl_plugin.structures import TrackSet
    tracks = TrackSet.load(work / 'tracks' / 'tiny.npz')  # BidirectionalTrackingHook
    assert tracks.num_frames == 6

    # the refiner's backbone starts from the FSD checkpoint's voxel encoder + Sparse UNet
    init_default_scope('mmdet3d')
    cfg = Config.fromfile(REFINER_FROM_FSD)
    cfg.model.backbone.init_cfg.checkpoint = str(ckpt)
    refiner = MODELS.build(cfg.model)
    refiner.init_weights()
    state = torch.load(ckpt, map_location='cpu', weights_only=False)['state_dict']
    copied = 0
    for name, value in refiner.backbone.state_dict().items():
        if name.startswith(('voxel_encoder.', 'unet.')):
            assert torch.equal(value, state['backbone.' + name]), name
            copied += 1
        else:
            assert 'backbone.' + name not in state  # the refiner's own output layer
    assert copied == sum(1 for k in state if k.startswith('backbone.'))
    assert torch.count_nonzero(refiner.backbone.unet.conv_input[0].weight) > 0
    from ctrl_plugin.utils.checkpoint import load_prefixed
    with pytest.raises(KeyError, match='no tensor named head'):
        load_prefixed(refiner.backbone, str(ckpt), 'head.')

    check_autolabel_chain(root, ckpt, tmp_path)
    check_benchmark(root, ckpt, tmp_path)


def check_benchmark(root, ckpt, tmp_path):
    """bench_detector quality (FSD on every 2nd frame, scored beside a baseline directory — here
    its own output) and speed print their tables."""
    import contextlib
    import io
    bench = load_tool('bench_detector', 'benchmarks')
    out = tmp_path / 'bench'
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert bench.main(['quality', FSD_SMOKE, str(ckpt), '--seq-root', str(root),
                           '--frame-interval', '2', '--out', str(out), '--name', 'FSD',
                           '--baseline', f'again={out / "FSD"}',
                           '--json', str(tmp_path / 'rows.json')]) == 0
        missed = bench.main(['quality', FSD_SMOKE, str(ckpt), '--seq-root', str(root),
                             '--frame-interval', '2', '--targets'])
        rc = bench.main(['speed', FSD_SMOKE, str(ckpt), '--seq-root', str(root),
                         '--frames', '2', '--threads', '1'])
        # what quality --json wrote, read back by summary
        assert bench.main(['summary', f'smoke={tmp_path / "rows.json"}', '--targets']) == 1
    text = buf.getvalue()
    assert 'on 1 frame in 2 of' in text and '(3 frames' in text and '| L2 % |' in text
    rows = json.loads((tmp_path / 'rows.json').read_text())['rows']
    assert [r['name'].split()[0] for r in rows] == ['FSD', 'again']
    for key in ('Car/AP', 'Car/APH', 'Pedestrian/APH', 'Cyclist/APH'):
        np.testing.assert_equal(rows[0][key], rows[1][key])  # the same boxes score the same
    assert not np.isnan(rows[0]['Car/AP'])  # (a class without GT in the tiny sequence: NaN)
    assert rows[0]['seconds_per_frame'] > 0 and rows[1]['seconds_per_frame'] is None
    # a 1-step smoke model misses the targets (and the tiny sequence has no GT of some class,
    # which counts as missed): exit 1, with what it missed
    assert missed == 1 and 'targets for fsd_smoke (' in text
    assert 'MISSED: Car L2 APH 0.00 < 50' in text and 'Pedestrian L2 APH nan < 35' in text
    assert rc in (0, 1) and 'parameters' in text and 'peak resident memory' in text
    assert '| smoke: FSD (' in text and 'every target: met by none' in text


def check_autolabel_chain(root, ckpt, tmp_path):
    """FSD's predictions → detections → tracks through the auto-labeller's mmdet3d stage."""
    from ctrl_plugin.apis import AutoLabeler
    from ctrl_plugin.structures import SequenceDetections, TrackSet
    cfg = dict(custom_imports=dict(imports=['ctrl_plugin']),
               detector=dict(type='mmdet3d', config=FSD_SMOKE, checkpoint=str(ckpt)),
               tracker=dict(type='BidirectionalImmortalTracker'),
               proposals=dict(rescorer=None, smoothing_window=5),
               track_data=dict(extra_width=2.0, max_points=64, seed=0),
               refiner=dict(config=None), postprocess=[],
               report=dict(max_sequences=1, bev_frames=1, shapes=1))
    res = AutoLabeler(cfg).run(str(root), str(tmp_path / 'labels'))
    assert not res.errors and res.stages['detector'].run == 1
    dets = SequenceDetections.load(tmp_path / 'labels' / 'detections' / 'tiny.npz')
    assert len(dets) == 6
    assert all(np.isfinite(f.bboxes_3d).all() for f in dets.frames)
    TrackSet.load(tmp_path / 'labels' / 'final' / 'tiny.npz')


def test_fsd_synthetic_2f_trains_by_iteration(tmp_path):
    """The bench's 2-frame config as shipped (iteration loop, one-cycle over ``max_iters``,
    checkpoints every quarter), shortened to 4 steps on a tiny sequence: the checkpoints fall
    at steps 2 and 4 and the learning rate has annealed to its floor at the last step."""
    root = tmp_path / 'seqs'
    write_sequence(root, 'tiny', make_frames(6),
                   dict(source='test', point_columns=['x', 'y', 'z', 'intensity', 't']))
    work = tmp_path / 'fsd2f'
    config = str(REPO / 'configs' / 'fsd' / 'fsd_synthetic_2f.py')
    opts = [f'{k}_dataloader.dataset.data_root={root}' for k in ('train', 'val', 'test')]
    opts += ['train_cfg.max_iters=4', 'train_cfg.val_interval=4', 'param_scheduler.0.end=4',
             'default_hooks.checkpoint.interval=2', 'train_dataloader.dataset.frame_interval=1']
    assert load_tool('train').main([config, '--work-dir', str(work), '--cfg-options',
                                    *opts]) == 0
    assert sorted(p.name for p in work.glob('iter_*.pth')) == ['iter_2.pth', 'iter_4.pth']
    assert (work / 'last_checkpoint').read_text().strip().endswith('iter_4.pth')
    state = torch.load(work / 'iter_4.pth', map_location='cpu', weights_only=False)
    assert state['meta']['iter'] == 4
    cfg = Config.fromfile(config)
    floor = cfg.lr / 100.0 / 1000.0  # eta_max / div_factor / final_div_factor
    np.testing.assert_allclose(state['optimizer']['param_groups'][0]['lr'], floor, rtol=1e-6)
