"""Bad input and faults, round 3: training on a small data set, killed and resumed training,
bad checkpoints, byte-identical rebuilds, misspelt config keys and the tools' ``error: …``
exit. Each case asserts the behaviour, not only that something was raised."""
import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS
from torch import nn

from ctrl_plugin.sequences import write_sequence
from ctrl_plugin.utils.cli import run_cli
from ctrl_plugin.utils.config_keys import (
    PROJECT_KEYS,
    ConfigKeyWarning,
    declared_keys,
    unknown_keys,
)
from tests.conftest import load_tool, make_frames, tool_path

REPO = Path(__file__).resolve().parents[2]
SMOKE = str(REPO / 'configs' / 'smoke' / 'ctrl_refiner_smoke.py')


def db_options(train_manifest, val_manifest, val_seq_root):
    return [f'train_dataloader.dataset.ann_file={train_manifest}',
            f'val_dataloader.dataset.ann_file={val_manifest}',
            f'test_dataloader.dataset.ann_file={val_manifest}',
            f'val_evaluator.seq_root={val_seq_root}', f'test_evaluator.seq_root={val_seq_root}']


@pytest.fixture(scope='module')
def tiny_preset(tmp_path_factory):
    """The ``tiny`` synthetic preset through the stage tools: sequences, v3 detections,
    tracks and one track database per split; returns ``{split: (manifest, seq root)}``."""
    root = tmp_path_factory.mktemp('tiny_preset')
    assert load_tool('synth').main(['--preset', 'tiny', '--out', str(root), '--workers', '1']) == 0
    out = {}
    for split in ('train', 'val'):
        seqs = root / 'tiny' / split
        dets, tracks, db = root / 'det' / split, root / 'trk' / split, root / 'db' / split
        assert load_tool('simulate_detections').main([str(seqs), '--out', str(dets)]) == 0
        assert load_tool('track').main([str(dets), '--seq-root', str(seqs), '--out',
                                        str(tracks), '--workers', '1']) == 0
        assert load_tool('create_track_data').main(['--seq-root', str(seqs), '--tracks',
                                                    str(tracks), '--out', str(db), '--split',
                                                    split, '--workers', '1']) == 0
        out[split] = (db / 'manifest.json', seqs)
    return out


def tiny_options(tiny_preset):
    (train, _), (val, val_root) = tiny_preset['train'], tiny_preset['val']
    return db_options(train, val, val_root)


# ---- batches of one ------------------------------------------------------------------------
def test_any_batch_norm_is_batch_norm_and_takes_a_row_of_one():
    """Built through the registry ('AnyBN1d'): with ≥ 2 rows exactly nn.BatchNorm1d; one row
    in training is normalised by the running statistics, which it leaves unchanged."""
    torch.manual_seed(0)
    ours = MODELS.build(dict(type='AnyBN1d', num_features=4, eps=1e-3, momentum=0.1))
    ref = nn.BatchNorm1d(4, eps=1e-3, momentum=0.1)
    ref.load_state_dict(ours.state_dict())
    x = torch.randn(6, 4)
    torch.testing.assert_close(ours(x), ref(x), rtol=0, atol=0)
    torch.testing.assert_close(ours.running_mean, ref.running_mean, rtol=0, atol=0)
    with pytest.raises(ValueError, match='more than 1 value per channel'):
        ref(x[:1])
    mean, var = ours.running_mean.clone(), ours.running_var.clone()
    one = x[:1].clone().requires_grad_(True)
    y = ours(one)
    expected = (one - mean) / torch.sqrt(var + 1e-3) * ours.weight + ours.bias
    torch.testing.assert_close(y, expected)
    y.sum().backward()
    assert ours.weight.grad is not None and torch.isfinite(one.grad).all()
    torch.testing.assert_close(ours.running_mean, mean, rtol=0, atol=0)
    torch.testing.assert_close(ours.running_var, var, rtol=0, atol=0)
    assert ours(torch.zeros(0, 4)).shape == (0, 4)


def test_smoke_config_trains_on_the_tiny_preset(tiny_preset, tmp_path):
    work = tmp_path / 'work'
    assert load_tool('train').main([SMOKE, '--work-dir', str(work), '--cfg-options',
                                    *tiny_options(tiny_preset)]) == 0
    assert (work / 'epoch_1.pth').is_file()


def one_point_track_db(tmp_path):
    """Three tracks (one per class) with exactly one point each: with batch size 2 the last
    batch of an epoch is one track with one point (one voxel at every UNet level)."""
    from ctrl_plugin.structures import FrameDetections, SequenceDetections
    from ctrl_plugin.track_database import build_sequence_track_data, write_database
    from ctrl_plugin.tracking import track_sequence
    seq = write_sequence(tmp_path / 'seqs', 'tiny', make_frames(12), {})
    dets = SequenceDetections('tiny', [FrameDetections(
        np.concatenate([f.gt.bboxes_3d + [0.3 + dx, 0, 0, 0, 0, 0, 0] for dx in (0, 8, 16)]),
        [0.8, 0.7, 0.6], [0, 1, 2]) for f in seq.frames])
    recs, gt, meta, stats = build_sequence_track_data(seq, track_sequence(
        dets, seq.timestamps, seq.poses), max_points=64)
    for r in recs:
        r['points'], r['point_frame'] = r['points'][:1], r['point_frame'][:1]
    (tmp_path / 'db').mkdir()
    write_database(str(tmp_path / 'db' / 'tiny.npz'), 'tiny', recs, gt, meta)
    manifest = tmp_path / 'db' / 'manifest.json'
    manifest.write_text(json.dumps(dict(split='train', sequences=[dict(
        name='tiny', file='tiny.npz', tracks=stats.tracks)], meta={})))
    assert len(recs) == 3
    return manifest, tmp_path / 'seqs'


def test_last_batch_of_one_track_with_one_point_trains(tmp_path):
    manifest, seq_root = one_point_track_db(tmp_path)
    work = tmp_path / 'work'
    assert load_tool('train').main([SMOKE, '--work-dir', str(work), '--cfg-options',
                                    *db_options(manifest, manifest, seq_root),
                                    'train_dataloader.batch_size=2',
                                    'train_dataloader.dataset.repeat_factors.Cyclist=1']) == 0
    state = torch.load(work / 'epoch_1.pth', map_location='cpu', weights_only=False)
    assert all(torch.isfinite(v).all() for v in state['state_dict'].values()
               if v.is_floating_point())


# ---- killed, resumed, reproduced ----------------------------------------------------------
def train_subprocess(config, work, options, *extra):
    env = dict(os.environ, OMP_NUM_THREADS='1', PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, str(REPO / 'tools' / 'train.py'), config,
                           '--work-dir', str(work), *extra, '--cfg-options', *options],
                          cwd=REPO, capture_output=True, text=True, timeout=600, env=env)


def weights(path):
    return torch.load(path, map_location='cpu', weights_only=False)['state_dict']


def test_sigkill_in_epoch_2_then_resume_equals_an_uninterrupted_run(tiny_preset, tmp_path):
    """Three training processes with one thread each: two uninterrupted runs with the same
    seed give equal weights; a run SIGKILLed in its second epoch and restarted with
    ``--resume`` (the latest checkpoint in its work dir) ends with the same weights too."""
    opts = [*tiny_options(tiny_preset), 'train_cfg.max_epochs=2', 'train_cfg.val_interval=10',
            'model.head.dropout=0.2', 'randomness.seed=3',
            'train_dataloader.dataset.repeat_factors.Cyclist=1']  # a short epoch
    runs = {}
    for name in ('a', 'b'):
        run = train_subprocess(SMOKE, tmp_path / name, opts)
        assert run.returncode == 0, run.stderr[-2000:]
        runs[name] = weights(tmp_path / name / 'epoch_2.pth')
    killer = tmp_path / 'killed.py'
    killer.write_text(f"_base_ = [{SMOKE!r}]\n"
                      "custom_imports = dict(imports=['ctrl_plugin', "
                      "'tests.reliability.kill_hook'], allow_failed_imports=False)\n"
                      "custom_hooks = [dict(type='IterationSeedHook'), "
                      "dict(type='KillAtIterationHook', epoch=1, iteration=2)]\n")
    part = tmp_path / 'part'
    run = train_subprocess(str(killer), part, opts)
    assert run.returncode == -signal.SIGKILL, run.stderr[-2000:]
    assert (part / 'epoch_1.pth').is_file() and not (part / 'epoch_2.pth').exists()
    run = train_subprocess(SMOKE, part, opts, '--resume')
    assert run.returncode == 0, run.stderr[-2000:]
    assert 'resumed' in (run.stdout + run.stderr).lower()
    resumed = weights(part / 'epoch_2.pth')
    for other in (runs['b'], resumed):
        assert other.keys() == runs['a'].keys()
        for key, value in runs['a'].items():
            torch.testing.assert_close(other[key], value, rtol=0, atol=0, msg=key)


# ---- data sets and checkpoints that cannot be trained from --------------------------------
def test_empty_track_database_is_a_clear_error(tiny_preset, tmp_path, capsys):
    empty = tmp_path / 'manifest.json'
    empty.write_text(json.dumps(dict(split='train', sequences=[], meta={})))
    (_, _), (val, val_root) = tiny_preset['train'], tiny_preset['val']
    argv = [SMOKE, '--work-dir', str(tmp_path / 'w'), '--cfg-options',
            *db_options(empty, val, val_root)]
    with pytest.raises(ValueError, match=f'no track of classes .* in {empty}'):
        load_tool('train').main(argv)
    assert run_cli(load_tool('train').main, argv) == 2
    assert capsys.readouterr().err.startswith('error: TrackDataset: no track of classes')


@pytest.fixture(scope='module')
def smoke_checkpoint(tiny_preset, tmp_path_factory):
    work = tmp_path_factory.mktemp('ckpt')
    assert load_tool('train').main([SMOKE, '--work-dir', str(work), '--cfg-options',
                                    *tiny_options(tiny_preset), 'train_cfg.val_interval=10']) == 0
    return work / 'epoch_1.pth'


@pytest.mark.parametrize('damage', ['missing', 'empty', 'truncated', 'not_torch'])
def test_missing_or_truncated_checkpoint_is_named(tiny_preset, smoke_checkpoint, tmp_path,
                                                  damage):
    path = tmp_path / 'bad.pth'
    if damage != 'missing':
        data = {'empty': b'', 'truncated': smoke_checkpoint.read_bytes()[:5000],
                'not_torch': b'PK\x05\x06' + bytes(18)}[damage]
        path.write_bytes(data)
    kind = FileNotFoundError if damage == 'missing' else ValueError
    opts = tiny_options(tiny_preset)
    train, test = load_tool('train'), load_tool('test')
    with pytest.raises(kind, match=f'load_from {path}'):
        train.main([SMOKE, '--work-dir', str(tmp_path / 'w'), '--cfg-options', *opts,
                    f'load_from={path}'])
    with pytest.raises(kind, match=f'--resume {path}'):
        train.main([SMOKE, '--work-dir', str(tmp_path / 'w'), '--resume', str(path),
                    '--cfg-options', *opts])
    with pytest.raises(kind, match=f'checkpoint {path}'):
        test.main([SMOKE, str(path), '--work-dir', str(tmp_path / 'w'), '--cfg-options', *opts])
    assert not (tmp_path / 'w' / 'epoch_1.pth').exists()  # nothing trained


def test_latest_checkpoint_cut_by_a_kill_is_named_on_resume(tiny_preset, smoke_checkpoint,
                                                            tmp_path):
    work = tmp_path / 'w'
    work.mkdir()
    cut = work / 'epoch_1.pth'
    cut.write_bytes(smoke_checkpoint.read_bytes()[:3000])
    (work / 'last_checkpoint').write_text(str(cut))
    with pytest.raises(ValueError, match=r'--resume \(the latest checkpoint in .*\) '
                       f'{cut} is not a torch checkpoint'):
        load_tool('train').main([SMOKE, '--work-dir', str(work), '--resume', '--cfg-options',
                                 *tiny_options(tiny_preset)])


def test_resume_from_inside_an_epoch_is_refused(tiny_preset, tmp_path):
    """A checkpoint saved by step (``by_epoch=False``) of an epoch-based training: mmengine
    would re-run its epoch from the first batch, so ``--resume`` refuses it, naming the file,
    the step and the epoch, before any training step (no checkpoint is written)."""
    work = tmp_path / 'w'
    opts = [*tiny_options(tiny_preset), 'train_cfg.val_interval=10',
            'default_hooks.checkpoint.by_epoch=False', 'default_hooks.checkpoint.interval=1',
            'default_hooks.checkpoint.max_keep_ckpts=-1']
    train = load_tool('train')
    assert train.main([SMOKE, '--work-dir', str(work), '--cfg-options', *opts]) == 0
    first = work / 'iter_1.pth'
    assert first.is_file()
    before = sorted(p.name for p in work.glob('*.pth'))
    with pytest.raises(ValueError, match=f'--resume {first} was saved at step 1, during epoch '
                       r'1 \(\d+ steps per epoch\): resuming would re-run .* Start again'):
        train.main([SMOKE, '--work-dir', str(work), '--resume', str(first), '--cfg-options',
                    *opts, 'train_cfg.max_epochs=2'])
    assert sorted(p.name for p in work.glob('*.pth')) == before


def test_checkpoint_of_another_config_is_refused(tiny_preset, smoke_checkpoint, tmp_path):
    other = str(REPO / 'configs' / 'synthetic' / 'ctrl_refiner_synthetic.py')
    train = load_tool('train')
    opts = tiny_options(tiny_preset)
    for extra in (['--resume', str(smoke_checkpoint)], []):
        load = [] if extra else [f'load_from={smoke_checkpoint}']
        with pytest.raises(ValueError, match=f'{smoke_checkpoint} does not fit the model of '
                           f'{other}: .*missing.*other shape: backbone'):
            train.main([other, '--work-dir', str(tmp_path / 'w'), *extra, '--cfg-options',
                        *opts, *load])
    # --allow-partial-load lets a load_from through (mmengine's non-strict load), not a resume
    from mmengine.runner import Runner
    args = train.parse_args([other, '--work-dir', str(tmp_path / 'w'), '--allow-partial-load',
                             '--cfg-options', *opts, f'load_from={smoke_checkpoint}'])
    cfg = train.build_cfg(args)
    train.check_start(Runner.from_cfg(cfg), cfg, allow_partial=True)


# ---- data files are byte-identical on a rebuild ----------------------------------------------
def test_two_builds_of_a_track_database_are_byte_identical(tiny_preset, tmp_path, monkeypatch):
    """The second build runs an hour "later": np.savez would stamp another member date, and
    the timings of a build would differ; neither is in the files."""
    src = tiny_preset['val'][0].parent
    seq_root = tiny_preset['val'][1]
    tracks = src.parent.parent / 'trk' / 'val'
    tool = load_tool('create_track_data')
    argv = ['--seq-root', str(seq_root), '--tracks', str(tracks), '--workers', '1']
    assert tool.main([*argv, '--out', str(tmp_path / 'a')]) == 0
    now = time.time()
    monkeypatch.setattr(time, 'time', lambda: now + 3600.0)
    assert tool.main([*argv, '--out', str(tmp_path / 'b')]) == 0
    names = sorted(p.name for p in (tmp_path / 'a').iterdir())
    assert 'manifest.json' in names and any(n.endswith('.npz') for n in names)
    for name in names:
        assert (tmp_path / 'a' / name).read_bytes() == (tmp_path / 'b' / name).read_bytes(), name
    assert 'seconds' not in (tmp_path / 'a' / 'manifest.json').read_text()


def test_trackset_and_detection_files_are_byte_identical(tiny_preset, tmp_path, monkeypatch):
    from ctrl_plugin.structures import SequenceDetections, TrackSet
    dets_dir = tiny_preset['val'][0].parent.parent.parent / 'det' / 'val'
    path = sorted(dets_dir.glob('*.npz'))[0]
    dets = SequenceDetections.load(path)
    ts = TrackSet.load(dets_dir.parent.parent / 'trk' / 'val' / path.name)
    dets.save(tmp_path / 'd1.npz')
    ts.save(tmp_path / 't1.npz')
    now = time.time()
    monkeypatch.setattr(time, 'time', lambda: now + 3600.0)
    dets.save(tmp_path / 'd2.npz')
    ts.save(tmp_path / 't2.npz')
    assert (tmp_path / 'd1.npz').read_bytes() == (tmp_path / 'd2.npz').read_bytes()
    assert (tmp_path / 't1.npz').read_bytes() == (tmp_path / 't2.npz').read_bytes()


# ---- config keys ------------------------------------------------------------------------------
def test_misspelt_top_level_key_is_warned_with_the_nearest_known_one(tmp_path):
    from ctrl_plugin.apis import load_config
    cfg = tmp_path / 'mine.py'
    cfg.write_text(f'_base_ = [{SMOKE!r}]\nrandomnes = dict(seed=1)\n')
    with pytest.warns(ConfigKeyWarning, match=r"top-level key 'randomnes' .* did you mean "
                      r"'randomness'\?"):
        loaded = load_config(str(cfg))
    assert loaded.randomnes == dict(seed=1)  # still loaded; the warning says it is unused
    with pytest.warns(ConfigKeyWarning, match=r"--cfg-options: top-level key 'trian_cfg'.*"
                      r"'train_cfg'"):
        load_config(SMOKE, cfg_options={'trian_cfg.max_epochs': 2})
    with warnings.catch_warnings():
        warnings.simplefilter('error', ConfigKeyWarning)
        load_config(SMOKE, cfg_options={'train_cfg.max_epochs': 2})


def test_every_key_of_the_project_configs_is_known():
    """PROJECT_KEYS keeps up with configs/: a new top-level variable in a config must be added
    there (or it would be reported to every user of that config)."""
    configs = sorted((REPO / 'configs').rglob('*.py'))
    assert configs
    for path in configs:
        assert unknown_keys(str(path)) == [], path
    declared = {k for p in configs for k in declared_keys(str(p))}
    assert 'point_cloud_range' in declared and 'detector' in PROJECT_KEYS


def test_keys_of_an_mmdet3d_model_zoo_base_are_known(tmp_path):
    cfg = tmp_path / 'zoo.py'
    cfg.write_text("_base_ = ['mmdet3d::pointpillars/pointpillars_hv_secfpn_8xb6-160e_kitti-3d-"
                   "car.py']\nvoxel_size = [0.2, 0.2, 4]\nmy_scale = 2\n")
    found = unknown_keys(str(cfg))
    assert [u.name for u in found] == ['my_scale']


# ---- the tools' error exit ------------------------------------------------------------------
def run_tool(name, *argv, env=None):
    return subprocess.run([sys.executable, str(tool_path(name)), *argv],
                          cwd=REPO, capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, **(env or {})))


def test_tools_print_error_and_exit_2_on_bad_input(tmp_path, tiny_sequence, capsys):
    root, seq = tiny_sequence
    pred = tmp_path / 'pred'
    pred.mkdir()
    (pred / f'{seq.name}.npz').write_bytes(b'')
    run = run_tool('evaluate', '--gt', str(root), '--pred', str(pred))
    assert run.returncode == 2 and 'Traceback' not in run.stderr
    assert run.stderr.startswith(f'error: prediction file {pred / seq.name}.npz: unreadable')
    run = run_tool('evaluate', '--gt', str(root), '--pred', str(pred), '--debug')
    assert run.returncode == 1 and 'Traceback' in run.stderr and 'ValueError' in run.stderr
    # a GT label outside the class list: refused by the reader, named, no bare KeyError
    import mmengine
    info = Path(seq.root) / 'sequence.pkl'
    content = mmengine.load(str(info))
    content['data_list'][1]['instances'][0]['bbox_label_3d'] = 5
    mmengine.dump(content, str(info))
    assert run_cli(load_tool('simulate_detections').main,
                   [str(root), '--out', str(tmp_path / 'dets')]) == 2
    assert 'data_list[1].instances[0].bbox_label_3d: 5' in capsys.readouterr().err


def test_run_cli_keeps_the_traceback_of_unexpected_errors(capsys, monkeypatch):
    from ctrl_plugin.sequences import read_sequence

    def ours(argv):
        read_sequence('/nonexistent/sequence')

    def library(argv):  # a ValueError raised outside the project's files: a bug, not input
        raise ValueError('unexpected')

    def message(argv):
        raise SystemExit('--out: is a file')

    assert run_cli(ours, []) == 2 and capsys.readouterr().err.startswith('error: ')
    with pytest.raises(ValueError, match='unexpected'):
        run_cli(library, [])
    with pytest.raises(TypeError):
        run_cli(lambda argv: None + 1, [])
    assert run_cli(message, []) == 2
    assert capsys.readouterr().err.startswith('error: --out: is a file')
    with pytest.raises(FileNotFoundError):
        run_cli(ours, ['--debug'])
    monkeypatch.setenv('CTRL_PLUGIN_DEBUG', '1')
    with pytest.raises(FileNotFoundError):
        run_cli(ours, [])
    monkeypatch.delenv('CTRL_PLUGIN_DEBUG')
    with pytest.raises(SystemExit) as exit_info:  # argparse's own exit code passes through
        run_cli(lambda argv: load_tool('evaluate').main(argv), ['--bogus'])
    assert exit_info.value.code == 2
    assert run_cli(lambda argv: 0, []) == 0 and run_cli(lambda argv: 1, []) == 1


# ---- a schedule of exactly 1 / pct_start steps ---------------------------------------------
def _one_cycle_lrs(cfg, total):
    from mmdet3d.registry import PARAM_SCHEDULERS
    opt = torch.optim.AdamW([torch.nn.Parameter(torch.zeros(1))], lr=1e-3)
    sched = PARAM_SCHEDULERS.build(dict(cfg, optimizer=opt, total_steps=total))
    out = [opt.param_groups[0]['lr']]
    for _ in range(total - 1):
        opt.step()
        sched.step()
        out.append(opt.param_groups[0]['lr'])
    return out


def test_one_cycle_schedule_of_ten_steps_does_not_divide_by_zero():
    """mmengine's OneCycleLR divides by zero when its warm-up phase has no steps (10 steps
    at pct_start 0.1: a small data set); SafeOneCycleLR (every config's) runs, and equals
    mmengine's wherever mmengine runs."""
    cfg = dict(eta_max=1e-3, pct_start=0.1, div_factor=100.0, final_div_factor=1000.0)
    with pytest.raises(ZeroDivisionError):
        _one_cycle_lrs(dict(cfg, type='OneCycleLR'), 10)
    lrs = _one_cycle_lrs(dict(cfg, type='SafeOneCycleLR'), 10)
    assert lrs[0] == pytest.approx(1e-5) and max(lrs) <= 1e-3 and lrs[-1] < 1e-6
    for total in (7, 11, 100):
        assert _one_cycle_lrs(dict(cfg, type='SafeOneCycleLR'), total) == _one_cycle_lrs(
            dict(cfg, type='OneCycleLR'), total)
