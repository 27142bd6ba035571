"""Auto-labelling trains the models its config names but that do not exist yet (``train_root``
/ ``--train-root``): the rescorer and the refiner on the simulated detector's tracks, and an
mmdet3d detector (the FSD smoke config) — then labels with them; models that exist are
reused, never retrained."""
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch

from ctrl_plugin.apis import AutoLabeler
from ctrl_plugin.apis.autolabel.training import stale_models
from ctrl_plugin.postprocess import TrackRescorer, track_labels
from ctrl_plugin.structures import SequenceDetections, TrackSet
from tests.apis.test_autolabel import config

REPO = Path(__file__).resolve().parents[2]
FSD_SMOKE = str(REPO / 'configs' / 'smoke' / 'fsd_smoke.py')


def test_missing_models_are_trained_then_used(tiny_root, tmp_path):  # noqa: F811
    models = tmp_path / 'models'
    cfg = config(str(models / 'refiner.pth'))
    cfg['proposals'] = dict(rescorer=str(models / 'rescorer.pkl'), smoothing_window=5)
    with pytest.raises(ValueError, match='refiner.checkpoint: no file .*--train-root'):
        AutoLabeler(cfg)
    out = tmp_path / 'out'
    res = AutoLabeler(cfg, train_root=str(tiny_root)).run(str(tiny_root), str(out))
    names = sorted(os.listdir(tiny_root))
    assert not res.errors and not res.training_errors and res.sequences == names
    trained = [k for k in res.stages if k.startswith('train ')]
    assert trained == ['train detect', 'train track', 'train rescorer', 'train trackdata',
                       'train refiner']
    assert res.stages['train detect'].run == 2 and res.stages['train trackdata'].tracks > 0
    # the refiner's checkpoint is the training run's last one, with its provenance
    work = out / 'training' / 'work_refiner_train'
    last = (work / 'last_checkpoint').read_text().strip()
    assert (models / 'refiner.pth').read_bytes() == Path(last).read_bytes()
    record = json.loads((models / 'refiner.pth.trained_on.json').read_text())
    assert record['inputs']['tracker'] == dict(type='BidirectionalImmortalTracker')
    assert record['sequences'] == names and record['seconds'] > 0
    # the rescorer is fitted on every training track (as `rescore_tracks.py fit`)
    model = pickle.load(open(models / 'rescorer.pkl', 'rb'))
    sets = [TrackSet.load(out / 'training' / 'tracks' / f'{n}.npz') for n in names]
    from ctrl_plugin.sequences import read_sequence
    labels = [track_labels(ts, read_sequence(tiny_root / n)) for ts, n in zip(sets, names)]
    again = TrackRescorer().fit(sets, labels)
    assert np.allclose(model.track_scores(sets[0]), again.track_scores(sets[0]))
    # the refiner's training proposals: cross-fitted rescoring, then smoothing
    manifest = json.loads((out / 'training' / 'trackdata' / 'manifest.json').read_text())
    assert [e['name'] for e in manifest['sequences']] == names
    # labelling used the new models; the quality table carries the points-free baselines
    for n in names:
        assert len(TrackSet.load(out / 'final' / f'{n}.npz')) > 0
    assert 'tracks smoothed (baseline)' in res.quality and 'ΔL2 APH' in res.quality
    # and the proposals through the labels' post-processing: the final labels without refiner
    assert 'proposals post-processed (baseline)' in res.quality
    car = [line[12:] for line in res.quality.splitlines() if line.startswith('Car ')]
    at = next(i for i, line in enumerate(car) if line.startswith('proposals post-processed'))
    assert car[at - 1].split('  ')[0] == 'proposals'
    assert 'train refiner' in (out / 'report.md').read_text()
    # a second run finds every model: nothing is trained again, the files are unchanged
    before = (models / 'refiner.pth').read_bytes()
    second = AutoLabeler(cfg, train_root=str(tiny_root)).run(str(tiny_root),
                                                             str(tmp_path / 'out2'))
    assert not [k for k in second.stages if k.startswith('train ')]
    assert (models / 'refiner.pth').read_bytes() == before
    assert second.stale_models == []
    # another tracker setting: both models were trained on other tracks, and say so
    other = dict(cfg, tracker=dict(type='BidirectionalImmortalTracker', score_threshold=0.3))
    stale = stale_models(AutoLabeler(other).settings)
    assert len(stale) == 2
    assert stale[0].startswith('proposals.rescorer') and 'tracker' in stale[0]
    assert stale[1].startswith('refiner.checkpoint') and 'tracker' in stale[1]
    assert 'track_data' not in stale[1]
    # a record without inputs (a model trained elsewhere) is not judged
    record.pop('inputs')
    (models / 'refiner.pth.trained_on.json').write_text(json.dumps(record))
    assert [m.split()[0] for m in stale_models(AutoLabeler(other).settings)] == [
        'proposals.rescorer']


def test_training_needs_labelled_sequences(tiny_root, tmp_path):  # noqa: F811
    cfg = config(str(tmp_path / 'refiner.pth'))
    (tmp_path / 'empty').mkdir()
    with pytest.raises(ValueError, match='train_root .*empty: no sequences'):
        AutoLabeler(cfg, train_root=str(tmp_path / 'empty')).run(str(tiny_root),
                                                                 str(tmp_path / 'out'))
    assert not (tmp_path / 'refiner.pth').exists()


def test_missing_fsd_checkpoint_is_trained_on_the_train_root(tmp_path):
    """FSD as the base detector with no checkpoint yet: the auto-labeller trains it through
    mmengine's train loop on the training sequences, then detects with it."""
    from ctrl_plugin.sequences import write_sequence
    from tests.conftest import make_frames
    root = tmp_path / 'seqs'
    write_sequence(root, 'tiny', make_frames(6),
                   dict(source='test', point_columns=['x', 'y', 'z', 'intensity', 't']))
    ckpt = tmp_path / 'models' / 'fsd.pth'
    cfg = dict(custom_imports=dict(imports=['ctrl_plugin']),
               detector=dict(type='mmdet3d', config=FSD_SMOKE, checkpoint=str(ckpt)),
               tracker=dict(type='BidirectionalImmortalTracker'),
               proposals=dict(rescorer=None, smoothing_window=None),
               refiner=dict(config=None), postprocess=[],
               report=dict(max_sequences=1, bev_frames=1, shapes=1))
    res = AutoLabeler(cfg, train_root=str(root)).run(str(root), str(tmp_path / 'out'))
    assert not res.errors and res.stages['train detector'].run == 1
    state = torch.load(ckpt, map_location='cpu', weights_only=False)
    assert any(k.startswith('backbone.') for k in state['state_dict'])
    assert json.loads((tmp_path / 'models' / 'fsd.pth.trained_on.json').read_text())[
        'sequences'] == ['tiny']
    assert res.stages['detector'].run == 1
    assert len(SequenceDetections.load(tmp_path / 'out' / 'detections' / 'tiny.npz')) == 6
