"""Every config under configs/ loads, keeps ≤ 1 level of _base_, and builds what it declares."""
import ast
from pathlib import Path

import pytest
from mmdet3d.registry import DATASETS, METRICS, MODELS
from mmengine.config import Config
from mmengine.registry import init_default_scope

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'configs'
CONFIGS = sorted(CONFIG_DIR.rglob('*.py'))


def _bases(path: Path):
    tree = ast.parse(path.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', '') == '_base_'
                                                for t in node.targets):
            value = ast.literal_eval(node.value)
            return [value] if isinstance(value, str) else list(value)
    return []


def test_configs_exist():
    assert CONFIGS, 'no configs found'


@pytest.mark.parametrize('path', CONFIGS, ids=lambda p: str(p.relative_to(CONFIG_DIR)))
def test_config_builds(path, tiny_sequence, tiny_track_db, tiny_waymo_track_db, tmp_path):
    for base in _bases(path):
        if base.startswith('mmdet3d::'):  # a config of mmdet3d's model zoo, as shipped
            continue
        assert not _bases((path.parent / base).resolve()), f'{path}: more than one _base_ level'
    cfg = Config.fromfile(str(path))
    if path.parent.name != '_base_' or path.name in ('default_runtime.py', 'autolabel.py'):
        assert 'ctrl_plugin' in cfg.custom_imports['imports']  # a runnable config
    init_default_scope(cfg.get('default_scope', 'mmdet3d'))
    root, _ = tiny_sequence
    if cfg.get('load_dim', 5) != 5:  # e.g. Waymo's 6 stored columns
        from ctrl_plugin.sequences import write_sequence
        from tests.conftest import make_frames
        root = tmp_path / f'seqs{cfg.load_dim}'
        write_sequence(root, 'tiny', make_frames(columns=cfg.load_dim),
                       dict(source='test', point_columns=[f'c{i}' for i in range(cfg.load_dim)]))
    manifest, seq_root = tiny_waymo_track_db if path.parent.name == 'ctrl' else tiny_track_db
    built = 0
    for split in ('train', 'val', 'test'):
        loader = cfg.get(f'{split}_dataloader')
        if loader is None:
            continue
        ds_cfg = loader['dataset'].copy()
        if ds_cfg['type'] == 'TrackDataset':  # a track-database config
            ds_cfg['ann_file'] = str(manifest)
            dataset = DATASETS.build(ds_cfg)
            assert len(dataset) >= 1
            sample = dataset[0]
            assert sample['inputs']['points'].shape[1] == cfg.point_columns
            assert sample['metas']['sequence_name'] == 'tiny'
            if split == 'train':
                assert 'cls_target' in sample['inputs']
        else:
            ds_cfg['data_root'] = str(root)
            interval = ds_cfg.get('frame_interval', 1)
            dataset = DATASETS.build(ds_cfg)
            assert len(dataset) == len(range(0, 5, interval))
            sample = dataset[0]
            # FSD configs append the time channel of their neighbour frames
            assert sample['inputs']['points'].shape[1] == cfg.get('point_channels', cfg.use_dim)
            meta = sample['data_samples'].metainfo
            assert meta['sequence_name'] == 'tiny' and 'frame_idx' in meta
        built += 1
    if 'model' in cfg:
        MODELS.build(cfg.model)
        built += 1
    if 'tta_pipeline' in cfg:  # TTA: the test dataset through the TTA pipeline, V views
        from mmdet3d.registry import TASK_UTILS
        ds_cfg = dict(cfg.test_dataloader['dataset'], ann_file=str(manifest),
                      pipeline=cfg.tta_pipeline)
        views = DATASETS.build(ds_cfg)[0]
        assert len(views['inputs']) == len(views['metas']) == 4
        assert [m['tta_view'][0][:2] for m in views['metas']] == [
            (False, False), (True, False), (False, True), (True, True)]
        MODELS.build(dict(cfg.tta_model, module=cfg.model))
        for step in cfg.get('postprocess', []):
            TASK_UTILS.build(step)
    if 'detector' in cfg and 'tracker' in cfg:  # an auto-labelling config: every stage builds
        from mmdet3d.registry import TASK_UTILS

        from ctrl_plugin.apis.autolabel import build_detector_source
        det = dict(cfg.detector)
        if det['type'] == 'mmdet3d' and str(det.get('config')).startswith('path/to/'):
            # the user's own detector (a placeholder): checked with a stand-in config
            det['config'] = str(CONFIG_DIR / 'smoke' / 'fsd_smoke.py')
        assert build_detector_source(det).name == det['type']
        TASK_UTILS.build(cfg.tracker)
        for step in cfg.postprocess:
            TASK_UTILS.build(step)
        if cfg.refiner.get('config'):
            assert (CONFIG_DIR.parent / cfg.refiner.config).is_file()
        built += 1
    for key in ('val_evaluator', 'test_evaluator'):
        if key in cfg:
            ev = cfg[key].copy()
            if 'seq_root' in ev:
                ev['seq_root'] = str(seq_root)
            METRICS.build(ev)
    if 'default_hooks' in cfg:  # the shared runtime: every hook builds
        from mmdet3d.registry import HOOKS, VISUALIZERS
        if 'visualizer' in cfg:  # the visualization hook needs the runner's visualizer
            VISUALIZERS.build(dict(cfg.visualizer, name=f'visualizer_{path.stem}'))
        for hook in cfg.default_hooks.values():
            HOOKS.build(hook)
        built += 1
    assert built, f'{path} declares nothing to build'


WAYMO_REFINER_CONFIGS = sorted((CONFIG_DIR / 'ctrl').glob('*.py'))


@pytest.mark.parametrize('path', WAYMO_REFINER_CONFIGS, ids=lambda p: p.name)
def test_waymo_refiner_config_trains_one_step_on_waymo_layout(path, tiny_waymo_track_db):
    """The paper configs run on Waymo-layout track databases (7 point columns): one
    training step of the model as configured, through the registry."""
    import torch

    from ctrl_plugin.datasets.transforms import collate_tracks
    cfg = Config.fromfile(str(path))
    init_default_scope('mmdet3d')
    manifest, _ = tiny_waymo_track_db
    dataset = DATASETS.build(dict(cfg.train_dataloader.dataset, ann_file=str(manifest)))
    batch = collate_tracks([dataset[i] for i in range(min(2, len(dataset)))])
    assert batch['points'].shape[1] == 7
    torch.manual_seed(0)
    model = MODELS.build(cfg.model)
    losses = model.loss(**model.data_preprocessor(batch, True))
    loss = sum(losses.values())
    assert torch.isfinite(loss)
    loss.backward()
    assert model.backbone.input_conv[0].weight.grad.abs().sum() > 0
    # a synthetic-layout (6-column) database is refused with a message, not a spconv assert
    batch6 = dict(batch, points=batch['points'][:, :6])
    import re
    with pytest.raises(ValueError, match=re.escape('feature_columns')):
        model.loss(**model.data_preprocessor(batch6, True))


def test_fsd_synthetic_2f_restates_the_9f_network():
    """configs/fsd/fsd_synthetic_2f.py repeats fsd_synthetic_9f.py's CPU-sized network and test
    pipeline (one _base_ level: a sibling, not a child); the copies must not drift apart."""
    two = Config.fromfile(str(CONFIG_DIR / 'fsd' / 'fsd_synthetic_2f.py'))
    nine = Config.fromfile(str(CONFIG_DIR / 'fsd' / 'fsd_synthetic_9f.py'))
    assert two.model.to_dict() == nine.model.to_dict()
    assert two.test_pipeline == nine.test_pipeline
    assert (two.load_dim, two.use_dim, two.voxel_size) == (nine.load_dim, nine.use_dim,
                                                           nine.voxel_size)
