"""The smoke config end to end through the mmdet3d-style CLIs: train → checkpoint → test."""
from pathlib import Path

import numpy as np
import pytest

from ctrl_plugin.structures import TrackSet
from tests.conftest import load_tool

REPO = Path(__file__).resolve().parents[2]


def test_train_checkpoint_test_metrics(tiny_track_db, tmp_path):
    manifest, seq_root = tiny_track_db
    work = tmp_path / 'work'
    opts = [f'train_dataloader.dataset.ann_file={manifest}',
            f'val_dataloader.dataset.ann_file={manifest}',
            f'test_dataloader.dataset.ann_file={manifest}',
            f'val_evaluator.seq_root={seq_root}', f'test_evaluator.seq_root={seq_root}',
            f'test_evaluator.out_dir={tmp_path / "refined"}']
    config = str(REPO / 'configs' / 'smoke' / 'ctrl_refiner_smoke.py')
    assert load_tool('train').main([config, '--work-dir', str(work), '--cfg-options', *opts]) == 0
    ckpt = work / 'epoch_1.pth'
    assert ckpt.is_file()
    # resume from the checkpoint works (nothing left to train: returns at once)
    assert load_tool('train').main([config, '--work-dir', str(work), '--resume',
                                    '--cfg-options', *opts]) == 0
    metrics = load_tool('test').main([config, str(ckpt), '--work-dir', str(work),
                                      '--cfg-options', *opts])
    assert 'refine/Car/L2_3D_APH' in metrics and 0.0 <= metrics['refine/Car/L2_3D_APH'] <= 1.0
    refined = TrackSet.load(tmp_path / 'refined' / 'tiny.npz')
    assert len(refined) >= 1 and refined.num_frames == 12
    check_benchmark_and_stage_table(config, ckpt, manifest, seq_root, tmp_path)
    check_tta_and_postprocess(config, ckpt, opts, seq_root, tmp_path, work)
    # a checkpoint of another model is refused (strict load), unless asked for
    other = str(REPO / 'configs' / 'synthetic' / 'ctrl_refiner_synthetic.py')
    with pytest.raises(SystemExit, match='does not fit the model'):
        load_tool('test').main([other, str(ckpt), '--work-dir', str(work), '--cfg-options',
                                *opts])


def check_tta_and_postprocess(config, ckpt, opts, seq_root, tmp_path, work):
    """tools/test.py --tta (TrackTTAModel over the double flip) and
    tools/stage_tools/postprocess.py on
    its output (the config's steps; then TCO with GT base boxes, resumable; then headings
    from motion)."""
    import json
    tta_opts = [o for o in opts if not o.startswith('test_evaluator.out_dir')]
    metrics = load_tool('test').main([config, str(ckpt), '--work-dir', str(work), '--tta',
                                      '--cfg-options', *tta_opts,
                                      f'test_evaluator.out_dir={tmp_path / "tta"}'])
    assert 0.0 <= metrics['refine/Car/L2_3D_APH'] <= 1.0
    tta = TrackSet.load(tmp_path / 'tta' / 'tiny.npz')
    plain = TrackSet.load(tmp_path / 'refined' / 'tiny.npz')
    assert [t.track_id for t in tta] == [t.track_id for t in plain]
    for a, b in zip(tta, plain):  # views mapped back: merged boxes stay near the plain ones
        assert np.abs(a.boxes_world[:, :2] - b.boxes_world[:, :2]).max() < 2.0
    post = load_tool('postprocess')
    out = tmp_path / 'post'
    assert post.main([str(tmp_path / 'tta'), '--seq-root', str(seq_root), '--out', str(out),
                      '--config', config, '--workers', '1', '--json',
                      str(tmp_path / 'post.json')]) == 0
    stats = json.loads((tmp_path / 'post.json').read_text())
    assert [s['type'] for s in stats['steps']] == ['EmptyBoxRemover', 'TrackCoherenceOptimizer']
    assert stats['sequences'] == 1 and TrackSet.load(out / 'tiny.npz').metainfo['postprocess']
    # up to date: a second run skips the sequence
    assert post.main([str(tmp_path / 'tta'), '--seq-root', str(seq_root), '--out', str(out),
                      '--config', config, '--json', str(tmp_path / 'post2.json')]) == 0
    assert json.loads((tmp_path / 'post2.json').read_text())['sequences'] == 0
    assert post.main([str(tmp_path / 'tta'), '--seq-root', str(seq_root), '--out',
                      str(tmp_path / 'gt'), '--steps', 'tco', '--gt-base']) == 0
    # headings from motion by its short name, after empty-box removal
    assert post.main([str(tmp_path / 'tta'), '--seq-root', str(seq_root), '--out',
                      str(tmp_path / 'motion'), '--steps', 'empty,motion', '--json',
                      str(tmp_path / 'motion.json')]) == 0
    stats = json.loads((tmp_path / 'motion.json').read_text())
    assert [s['type'] for s in stats['steps']] == ['EmptyBoxRemover', 'HeadingFromMotion']
    assert 'heading_from_motion' in TrackSet.load(tmp_path / 'motion' / 'tiny.npz').metainfo


def check_benchmark_and_stage_table(config, ckpt, manifest, seq_root, tmp_path):
    """bench_refiner (quality and speed) and the main job's comparison table on the smoke
    model: the tables print, a missed target exits 1."""
    import contextlib
    import io
    evaluate = load_tool('evaluate')
    assert evaluate.main(['--gt', str(seq_root), '--pred', str(tmp_path / 'refined'),
                          '--json', str(tmp_path / 'refined.json')]) == 0
    bench = load_tool('bench_refiner', 'benchmarks')
    js = str(tmp_path / 'refined.json')

    def run(fn, argv):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = fn(argv)
        return rc, buf.getvalue()

    # the same file as tracker, baseline and refined output: a gain of 0 misses the +6
    # target and the +2 margin over the best baseline (the smoke data holds only cars)
    rc, out = run(bench.main, ['quality', '--tracks', js, '--refined', js, '--baseline',
                               f'smoothing={js}'])
    assert rc == 1 and '+0.00 (NO)' in out
    assert 'Car L2 APH ≥ best baseline (smoothing) + 2 -> +0.00 (NO)' in out
    assert 'Cyclist: no GT, not scored' in out
    rc, out = run(bench.main, ['speed', config, str(ckpt), '--manifest', str(manifest),
                               '--threads', '1', '--train-iters', '1'])
    assert rc == 0, out
    assert 'parameters' in out and 'tracks/s' in out and 'peak resident memory' in out
    rc, out = run(load_tool('compare_results').main, ['--stage', f'tracks={js}', '--stage',
                                                     f'refined={js}', '--reference', 'tracks'])
    assert rc == 0 and 'Cyclist' in out and '+0.00' in out


def test_train_over_two_processes_on_cpu(tiny_track_db, tmp_path):
    """``torchrun --nproc_per_node 2 tools/train.py CONFIG --launcher pytorch`` on CPU: the
    gloo process group, DDP without device ids, mmengine's distributed sampler; both ranks end
    with the same weights and rank 0 writes the checkpoint."""
    import os
    import subprocess
    import sys

    import torch
    manifest, seq_root = tiny_track_db
    work = tmp_path / 'ddp'
    opts = [f'train_dataloader.dataset.ann_file={manifest}',
            f'val_dataloader.dataset.ann_file={manifest}', f'val_evaluator.seq_root={seq_root}',
            'train_cfg.val_interval=5']
    config = str(REPO / 'configs' / 'smoke' / 'ctrl_refiner_smoke.py')
    run = subprocess.run([sys.executable, '-m', 'torch.distributed.run', '--standalone',
                          '--nproc_per_node', '2', str(REPO / 'tools' / 'train.py'), config,
                          '--work-dir', str(work), '--launcher', 'pytorch', '--cfg-options',
                          *opts], cwd=REPO, capture_output=True, text=True, timeout=600,
                         env=dict(os.environ, OMP_NUM_THREADS='1'))
    # on failure: the end of stdout, and the start of stderr too (a rank's own error comes
    # before torchrun's traceback of the other ranks)
    assert run.returncode == 0, (run.stdout[-2000:] + run.stderr[:3000] + '\n…\n'
                                 + run.stderr[-2000:])
    log = run.stdout + run.stderr
    assert 'Distributed training: True' in log and "backend='gloo'" in log
    state = torch.load(work / 'epoch_1.pth', map_location='cpu', weights_only=False)
    keys = list(state['state_dict'])
    assert any(k.startswith('backbone.') for k in keys)
    assert not any(k.startswith('module.') for k in keys)  # saved unwrapped, loadable alone
