import os
import stat

import pytest

from ctrl_plugin.utils.io import atomic_directory, atomic_write


def test_atomic_write_permissions_and_failure(tmp_path):
    path = tmp_path / 'f.bin'
    with atomic_write(path, 'wb') as fh:
        fh.write(b'new')
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    with pytest.raises(RuntimeError):
        with atomic_write(path, 'wb') as fh:
            fh.write(b'partial')
            raise RuntimeError('boom')
    assert path.read_bytes() == b'new' and os.listdir(tmp_path) == ['f.bin']


def test_atomic_directory_swaps_and_keeps_on_failure(tmp_path):
    target = tmp_path / 'd'
    with atomic_directory(target) as tmp:
        open(os.path.join(tmp, 'a'), 'w').close()
    assert os.listdir(target) == ['a']
    assert stat.S_IMODE(target.stat().st_mode) & 0o055  # group/other can read
    with pytest.raises(ValueError):
        with atomic_directory(target) as tmp:
            open(os.path.join(tmp, 'b'), 'w').close()
            raise ValueError('bad input')
    assert os.listdir(target) == ['a'] and os.listdir(tmp_path) == ['d']
