"""The track-database manifest reader: corrupt or malformed manifests are named."""
import pytest


def test_corrupt_manifest_is_named(tmp_path):
    from mmdet3d.registry import DATASETS

    from ctrl_plugin.track_database import read_manifest
    bad = tmp_path / 'manifest.json'
    bad.write_text('{"sequences": [')
    with pytest.raises(ValueError, match=f'manifest {bad}: not valid JSON'):
        read_manifest(bad)
    with pytest.raises(ValueError, match='TrackDataset: manifest .*not valid JSON'):
        DATASETS.build(dict(type='TrackDataset', ann_file=str(bad), test_mode=True))
    bad.write_text('{"sequences": [{"name": "a"}]}')
    with pytest.raises(ValueError, match=r'sequences\[0\]\.file: missing'):
        read_manifest(bad)
    bad.write_text('[]')
    with pytest.raises(ValueError, match='field "sequences"'):
        read_manifest(bad)
