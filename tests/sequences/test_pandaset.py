"""PandaSet seq 002 (shared/data, CC BY 4.0 + PandaSet terms); skipped when absent."""
import numpy as np

from ctrl_plugin.geometry import count_points_in_boxes
from ctrl_plugin.sequences.statistics import sequence_statistics
from tests.conftest import requires_pandaset


@requires_pandaset
def test_reads_76_ego_frames_with_points_in_gt(pandaset_sequence):
    seq = pandaset_sequence
    assert len(seq) == 76
    assert [f.sample_idx for f in seq.frames][55:57] == [55, 59]  # frames 56-58 have no points
    assert np.all(np.diff(seq.timestamps) > 0.05)
    nums = np.concatenate([f.gt.num_lidar_pts for f in seq.frames])
    labels = np.concatenate([f.gt.labels for f in seq.frames])
    assert set(np.unique(labels)) == {0, 1, 2}
    assert np.median(nums) >= 10  # all GT boxes (Car/Pedestrian/Cyclist) together
    assert np.median(nums[labels == 0]) >= 10 and np.median(nums[labels == 2]) >= 10
    # this log's pedestrians are mostly far away: median ~3 points, a quarter with > 10
    ped = nums[labels == 1]
    assert np.median(ped) < 10 and np.mean(ped >= 10) > 0.2


@requires_pandaset
def test_points_are_in_ego_frame_and_counts_match(pandaset_sequence):
    seq = pandaset_sequence
    pts = seq.load_points(10)
    assert pts.shape[1] == 5 and pts.dtype == np.float32
    # ego frame: the sensor is at the origin, so the cloud is centred near (0, 0)
    assert np.abs(np.median(pts[:, :2], axis=0)).max() < 15.0
    gt = seq.frames[10].gt
    np.testing.assert_array_equal(count_points_in_boxes(pts, gt.bboxes_3d), gt.num_lidar_pts)


@requires_pandaset
def test_statistics(pandaset_sequence):
    stats = sequence_statistics(pandaset_sequence)
    assert stats.frames == 76 and 7.0 < stats.duration_s < 8.5
    assert stats.per_class['Car'].tracks > 10
    assert stats.mean_points_per_frame > 50_000


def test_sequence_without_cuboids_is_unlabelled(tmp_path):
    """A PandaSet directory without cuboids.parquet (the user's own, unlabelled data) is read
    with GT None in every frame, points and poses as with the cuboids."""
    import os

    from ctrl_plugin.sequences import PandaSetReader
    from tests.conftest import PANDASET_DIR
    copy = tmp_path / 'pandaset_002'
    copy.mkdir()
    for name in os.listdir(PANDASET_DIR):
        if name != 'cuboids.parquet':
            os.symlink(PANDASET_DIR / name, copy / name)
    bare, full = PandaSetReader(copy), PandaSetReader(PANDASET_DIR)
    assert not bare.labelled and full.labelled and len(bare) == len(full) == 76
    a, b = bare.read_frame(bare.frames[0]), full.read_frame(full.frames[0])
    assert a.gt is None and b.gt is not None and len(b.gt) > 0
    assert (a.points == b.points).all() and (a.ego2world == b.ego2world).all()
