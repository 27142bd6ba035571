
import numpy as np
import pytest

from ctrl_plugin.geometry import count_points_in_boxes
from ctrl_plugin.sequences import read_sequence
from ctrl_plugin.simulation import (
    WORLD_PRESETS,
    World,
    WorldConfig,
    generate_frames,
    generate_split,
    shapes,
)


@pytest.fixture(scope='module')
def tiny_frames():
    return list(generate_frames(0, WORLD_PRESETS['tiny']))


def test_deterministic_by_seed(tiny_frames):
    again = list(generate_frames(0, WORLD_PRESETS['tiny']))
    np.testing.assert_array_equal(again[7].points, tiny_frames[7].points)
    np.testing.assert_array_equal(again[7].gt.bboxes_3d, tiny_frames[7].gt.bboxes_3d)
    other = next(iter(generate_frames(1, WORLD_PRESETS['tiny'])))
    assert other.points.shape != tiny_frames[0].points.shape or not np.array_equal(
        other.points, tiny_frames[0].points)


def test_frames_points_and_gt(tiny_frames):
    assert len(tiny_frames) == 20
    stamps = [f.timestamp for f in tiny_frames]
    np.testing.assert_allclose(np.diff(stamps), 0.1)
    f = tiny_frames[5]
    assert f.points.dtype == np.float32 and f.points.shape[1] == 5
    assert np.linalg.norm(f.points[:, :2], axis=1).max() <= 75.5  # sensor range
    assert {0, 1, 2} >= set(f.gt.labels.tolist()) and len(f.gt) > 5
    np.testing.assert_array_equal(f.gt.num_lidar_pts, count_points_in_boxes(f.points,
                                                                             f.gt.bboxes_3d))
    assert np.hypot(*f.gt.bboxes_3d[:, :2].T).max() <= 75.0  # GT range
    # a near car gets many points, and some objects are occluded / far (few points)
    nums = np.concatenate([fr.gt.num_lidar_pts for fr in tiny_frames])
    assert nums.max() > 200 and (nums <= 5).mean() > 0.05


def test_track_ids_are_consistent_over_time(tiny_frames):
    ids0 = dict(zip(tiny_frames[0].gt.track_ids, tiny_frames[0].gt.bboxes_3d))
    ids1 = dict(zip(tiny_frames[1].gt.track_ids, tiny_frames[1].gt.bboxes_3d))
    common = set(ids0) & set(ids1)
    assert len(common) >= 5
    for tid in common:  # < 2 m of motion per 0.1 s, in ego frames that move too
        assert np.linalg.norm(ids0[tid][:2] - ids1[tid][:2]) < 3.5
        np.testing.assert_allclose(ids0[tid][3:6], ids1[tid][3:6])


def test_meshes_stay_inside_their_box():
    for builder, size in ((shapes.car, (4.5, 1.9, 1.6)), (shapes.pedestrian, (0.8, 0.8, 1.75)),
                          (shapes.cyclist, (1.8, 0.7, 1.7))):
        v = builder(*size).vertices
        assert np.all(np.abs(v[:, 0]) <= size[0] / 2 + 1e-9)
        assert np.all(np.abs(v[:, 1]) <= size[1] / 2 + 1e-9)
        assert v[:, 2].min() >= -1e-9 and v[:, 2].max() <= size[2] + 1e-9


def test_world_sizes_and_motions():
    w = World(3, WorldConfig(num_frames=50))
    cars = [a for a in w.agents if a.label == 0]
    lengths = np.array([a.size[0] for a in cars])
    assert 3.8 < lengths.mean() < 5.2
    moving = [a for a in cars if np.hypot(a.x[-1] - a.x[0], a.y[-1] - a.y[0]) > 5]
    parked = [a for a in cars if np.hypot(a.x[-1] - a.x[0], a.y[-1] - a.y[0]) < 1e-6]
    assert moving and parked
    assert any(not a.active.all() for a in w.agents)  # short-lived agents exist


def test_generate_split_caches(tmp_path):
    out = generate_split(str(tmp_path), 'tiny', ['val'], num_frames=3, progress=False)
    path = out['val'][0]
    seq = read_sequence(path)
    assert len(seq) == 3 and seq.metainfo['source'] == 'synthetic'
    mtime = (tmp_path / 'tiny' / 'val' / 'synth_01000' / 'sequence.pkl').stat().st_mtime
    generate_split(str(tmp_path), 'tiny', ['val'], num_frames=3, progress=False)
    assert (tmp_path / 'tiny' / 'val' / 'synth_01000' / 'sequence.pkl').stat().st_mtime == mtime
    with pytest.raises(ValueError, match='unknown preset'):
        generate_split(str(tmp_path), 'nope')


def test_presets_have_disjoint_seeds():
    import itertools
    for name, cfg in WORLD_PRESETS.items():
        for (a, sa), (b, sb) in itertools.combinations(cfg.splits.items(), 2):
            assert not set(sa) & set(sb), f'{name}: splits {a} and {b} share seeds'
    assert {'train', 'val', 'test'} <= set(WORLD_PRESETS['bench'].splits)


def test_cache_is_invalidated_by_another_configuration(tmp_path, capsys):
    from ctrl_plugin.sequences import read_sequence
    from ctrl_plugin.simulation import config_hash, generate_split
    out = generate_split(str(tmp_path), 'tiny', ['val'], num_frames=2, progress=False)
    path = out['val'][0]
    assert len(read_sequence(path)) == 2
    generate_split(str(tmp_path), 'tiny', ['val'], num_frames=2, progress=False)  # cached
    assert 'another configuration' not in capsys.readouterr().out
    generate_split(str(tmp_path), 'tiny', ['val'], num_frames=3, progress=False)
    assert 'another configuration' in capsys.readouterr().out
    assert len(read_sequence(path)) == 3
    assert config_hash(WORLD_PRESETS['bench']) != config_hash(WORLD_PRESETS['bench_v1'])
    assert WORLD_PRESETS['bench_v1'].world.clutter_reflectivity is None
    assert WORLD_PRESETS['bench_v1'].splits == WORLD_PRESETS['bench'].splits


def test_clutter_reflectivity_is_drawn_per_object_without_changing_the_scene():
    from dataclasses import replace

    from ctrl_plugin.simulation import World
    cfg = WORLD_PRESETS['tiny'].world
    new, old = World(5, cfg), World(5, replace(cfg, clutter_reflectivity=None))
    assert [(o.x, o.y) for o in new.statics] == [(o.x, o.y) for o in old.statics]
    assert len({o.reflectivity for o in old.statics}) <= 3  # one constant per kind
    refl = np.array([o.reflectivity for o in new.statics])
    assert len(np.unique(refl)) == len(refl) and refl.min() >= 0.1 and refl.max() <= 0.9


def test_fast_crossers_are_added_to_the_same_world():
    from dataclasses import replace

    from ctrl_plugin.simulation import config_hash
    cfg = WORLD_PRESETS['tiny'].world
    plain, crossing = World(5, cfg), World(5, replace(cfg, num_fast_crossers=4))
    n = len(plain.agents)
    assert len(crossing.agents) == n + 4
    for a, b in zip(plain.agents, crossing.agents[:n]):  # everything else unchanged
        assert a.track_id == b.track_id and np.array_equal(a.x, b.x)
    for agent in crossing.agents[n:]:
        assert agent.label == 2 and agent.active.any()
        on = np.flatnonzero(agent.active)
        step = np.hypot(np.diff(agent.x[on]), np.diff(agent.y[on]))
        assert np.all((step > 0.8 - 1e-6) & (step < 1.3 + 1e-6))  # metres per 0.1 s frame
        motion = np.arctan2(np.diff(agent.y[on]), np.diff(agent.x[on]))  # heading = motion
        assert np.allclose(np.cos(motion - agent.yaw[on][:-1]), 1.0, atol=1e-6)
    # the caches of worlds without crossers stay valid
    assert config_hash(WORLD_PRESETS['bench']) == config_hash(replace(
        WORLD_PRESETS['bench'], world=replace(WORLD_PRESETS['bench'].world, num_fast_crossers=0)))
    assert config_hash(WORLD_PRESETS['bench_crossing']) != config_hash(WORLD_PRESETS['bench'])
