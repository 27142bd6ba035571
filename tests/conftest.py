"""Shared fixtures: repository paths, the shared PandaSet sequence, tiny sequences."""
import os
from pathlib import Path

import numpy as np
import pytest
import torch

import ctrl_plugin  # noqa: F401  (registers modules, applies compat fixes)
from ctrl_plugin.geometry import yaw_pose
from ctrl_plugin.sequences import FrameData, write_sequence
from ctrl_plugin.structures import GTInstances

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get('CTRL_SHARED', REPO.parent / 'shared'))
PANDASET_DIR = SHARED / 'data' / 'pandaset_002'

requires_pandaset = pytest.mark.skipif(
    not (PANDASET_DIR / 'poses.npz').is_file(),
    reason=f'PandaSet sequence not found at {PANDASET_DIR} (set CTRL_SHARED to the shared/ dir)')


def tool_path(name: str, folder: str = 'tools') -> Path:
    """``<repo>/<folder>/<name>.py``, or ``<folder>/<group>/<name>.py`` (the tool groups as in
    mmdet3d)."""
    path = REPO / folder / f'{name}.py'
    if not path.is_file():
        (path,) = (REPO / folder).glob(f'*/{name}.py')
    return path


def train_then_test(config: str, work: Path, opts: list) -> tuple:
    """``tools/train.py`` then ``tools/test.py`` of a detector config (``--cfg-options
    opts``); asserts the first epoch's checkpoint and a Car L2 APH in [0, 1]; returns
    ``(checkpoint, metrics)``."""
    assert load_tool('train').main([config, '--work-dir', str(work), '--cfg-options',
                                    *opts]) == 0
    ckpt = work / 'epoch_1.pth'
    assert ckpt.is_file()
    metrics = load_tool('test').main([config, str(ckpt), '--work-dir', str(work),
                                      '--cfg-options', *opts])
    aph = [v for k, v in metrics.items() if k.endswith('Car/L2_3D_APH')]
    assert len(aph) == 1 and 0.0 <= aph[0] <= 1.0
    return ckpt, metrics


def load_tool(name: str, folder: str = 'tools'):
    """The script :func:`tool_path` imported as a module (its ``main`` callable)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, tool_path(name, folder))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def make_frames(num_frames: int = 5, seed: int = 0, columns: int = 5):
    """A tiny synthetic sequence: one car driving at 10 m/s past a moving ego, 10 Hz.

    Points: 200 random ground points + 50 points sampled inside the car box (ego frame).
    """
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(num_frames):
        ego2world = yaw_pose(2.0 * i, 0.5 * i, 0.0, 0.05 * i)
        car_world = np.array([[10.0 + 1.0 * i, 3.0, 0.0, 4.5, 1.9, 1.6, 0.1]])
        from ctrl_plugin.geometry import world_to_ego_boxes
        car = world_to_ego_boxes(car_world, ego2world)
        ground = np.c_[rng.uniform(-40, 40, (200, 2)), np.full(200, -0.1)]
        local = rng.uniform(-0.45, 0.45, (50, 3)) * car[0, 3:6]
        c, s = np.cos(car[0, 6]), np.sin(car[0, 6])
        inside = np.c_[car[0, 0] + local[:, 0] * c - local[:, 1] * s,
                       car[0, 1] + local[:, 0] * s + local[:, 1] * c,
                       car[0, 2] + car[0, 5] / 2 + local[:, 2]]
        xyz = np.vstack([ground, inside])
        extra = rng.uniform(0, 1, (xyz.shape[0], columns - 3))
        pts = np.c_[xyz, extra].astype(np.float32)
        gt = GTInstances(car, [0], ['car_a'], [50])
        frames.append(FrameData(0.1 * i, ego2world, pts, gt, 1000 + i))
    return frames


@pytest.fixture
def tiny_sequence(tmp_path):
    """A 5-frame sequence written in the project's format; returns (root, Sequence)."""
    seq = write_sequence(tmp_path / 'seqs', 'tiny', make_frames(),
                         dict(source='test', point_columns=['x', 'y', 'z', 'intensity', 't']))
    return tmp_path / 'seqs', seq


@pytest.fixture(scope='session')
def pandaset_sequence(tmp_path_factory):
    """PandaSet seq 002 converted once per test session into our format."""
    if not (PANDASET_DIR / 'poses.npz').is_file():
        pytest.skip(f'PandaSet sequence not found at {PANDASET_DIR}')
    from ctrl_plugin.sequences import PandaSetReader
    reader = PandaSetReader(PANDASET_DIR)
    root = tmp_path_factory.mktemp('pandaset')
    return write_sequence(root, reader.name, reader, reader.metainfo)


def _track_db(tmp_path, name: str, columns: int, metainfo: dict):
    import json

    from ctrl_plugin.structures import FrameDetections, SequenceDetections
    from ctrl_plugin.track_database import build_sequence_track_data, write_database
    from ctrl_plugin.tracking import track_sequence
    seq_root = tmp_path / f'{name}_seqs'
    seq = write_sequence(seq_root, 'tiny', make_frames(12, columns=columns), metainfo)
    # one track per class: the car, and two copies 8 m and 16 m aside labelled 1 and 2
    dets = SequenceDetections('tiny', [FrameDetections(
        np.concatenate([f.gt.bboxes_3d + [0.3 + dx, 0, 0, 0, 0, 0, 0] for dx in (0, 8, 16)]),
        [0.8, 0.7, 0.6], [0, 1, 2]) for f in seq.frames])
    ts = track_sequence(dets, seq.timestamps, seq.poses)
    out = tmp_path / name
    out.mkdir()
    recs, gt, meta, stats = build_sequence_track_data(seq, ts, max_points=64)
    write_database(str(out / 'tiny.npz'), 'tiny', recs, gt, meta)
    manifest = out / 'manifest.json'
    manifest.write_text(json.dumps(dict(split='val', sequences=[dict(
        name='tiny', file='tiny.npz', tracks=stats.tracks)], meta={})))
    return manifest, seq_root


@pytest.fixture
def tiny_track_db(tmp_path):
    """A tiny track database: (manifest path, sequence root) for TrackDataset configs;
    points ``x, y, z, intensity, f4`` + ``time_enc`` (the synthetic layout, 6 columns)."""
    return _track_db(tmp_path, 'tdb', 5, {})


@pytest.fixture
def tiny_waymo_track_db(tmp_path):
    """As :func:`tiny_track_db` with Waymo's point layout: ``x, y, z, intensity, elongation,
    mask_index`` + ``time_enc`` (7 columns)."""
    from ctrl_plugin.sequences.waymo_infos import WAYMO_POINT_COLUMNS
    return _track_db(tmp_path, 'tdb_waymo', 6, dict(point_columns=WAYMO_POINT_COLUMNS))


@pytest.fixture
def one_thread():
    """Bitwise equality needs one intra-op thread: with two, the CPU sparse-conv / scatter
    reductions are not bitwise deterministic (two uninterrupted runs of the refiner differ by
    ~5e-3; an untrained FSD's near-tied boxes move by centimetres or swap places)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
