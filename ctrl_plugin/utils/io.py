"""Atomic writes (a reader sees the old content or the new content, never a partial one) and a
checked ``.npz`` reader."""
import contextlib
import hashlib
import json
import os
import pickle
import shutil
import tempfile
import zipfile
from typing import Any, Dict, Iterator, Optional, Sequence, Union

import numpy as np

PathLike = Union[str, os.PathLike]


@contextlib.contextmanager
def atomic_write(path: PathLike, mode: str = 'wb') -> Iterator:
    """Open a temporary file next to ``path``; on success rename it over ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched.
    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', dir=directory)
    try:
        # mkstemp creates 0600 files; give the result the permissions of a normal open()
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_directory(path: PathLike) -> Iterator[str]:
    """Yield a fresh temporary directory; on success it replaces ``path`` as a whole.

    An existing ``path`` is kept until the new directory is complete, then swapped out and
    deleted. On an exception the temporary directory is deleted and ``path`` is untouched.
    """
    path = os.path.abspath(os.fspath(path))
    parent = os.path.dirname(path)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix='.' + os.path.basename(path) + '.tmp-', dir=parent)
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp creates 0700 directories
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if os.path.exists(path):
        old = tempfile.mkdtemp(prefix='.' + os.path.basename(path) + '.old-', dir=parent)
        os.rmdir(old)
        os.replace(path, old)
    os.replace(tmp, path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


# the date of every member of the archives write_npz writes (the zip format's earliest):
# np.savez stamps the current time, so two writes of the same arrays differ in bytes
_NPZ_DATE = (1980, 1, 1, 0, 0, 0)


def write_npz(fh, **arrays) -> None:
    """``np.savez(fh, **arrays)`` with fixed member dates: the same arrays give the same
    bytes (content keys of a rebuilt file do not change). Uncompressed, like ``np.savez``;
    ``np.load`` reads it. ``fh``: a binary file object (e.g. of :func:`atomic_write`)."""
    with zipfile.ZipFile(fh, 'w', compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f'{name}.npy', date_time=_NPZ_DATE)
            info.external_attr = 0o644 << 16
            with zf.open(info, 'w', force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


@contextlib.contextmanager
def _open_npz(path: str, what: str):
    """``np.load`` of ``path`` with the errors of :func:`read_npz`: FileNotFoundError naming
    ``what`` and the file; any error of reading it (in the ``with`` body too) a ValueError."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f'{what} {path} does not exist')
    try:
        with np.load(path, allow_pickle=False) as data:
            yield data
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, pickle.UnpicklingError) as err:
        raise ValueError(f'{what} {path}: unreadable (truncated, empty or not an .npz): '
                         f'{err!r}') from err


def npz_members(path: PathLike, what: str = 'file') -> list:
    """Member names of the ``.npz`` at ``path`` (nothing else is read); the errors of
    :func:`read_npz` (FileNotFoundError, ValueError naming ``what`` and the file)."""
    with _open_npz(os.fspath(path), what) as data:
        return list(data.files)


def read_npz(path: PathLike, names: Optional[Sequence[str]] = None, what: str = 'file',
             optional: Sequence[str] = ()) -> Dict[str, Any]:
    """Members of the ``.npz`` at ``path`` as arrays, each read once (indexing an ``NpzFile``
    re-reads the member on every access): ``names`` (None: every member) plus those of
    ``optional`` that are present.

    Raises:
        FileNotFoundError: naming ``what`` and the file.
        ValueError: a missing member, or a truncated / zero-byte / non-npz file, naming the
            file and the member (the cause chained) — never a raw ``BadZipFile``/``EOFError``.
    """
    path = os.fspath(path)
    with _open_npz(path, what) as data:
        files = list(data.files)
        wanted = files if names is None else [*names, *optional]
        values = {n: data[n] for n in wanted if n in files}
    missing = [n for n in names or () if n not in values]
    if missing:
        raise ValueError(f'{what} {path}: missing field(s) {missing} (has {sorted(files)})')
    return values


def content_key(paths: Sequence[PathLike], settings: Any = None) -> str:
    """A short hex key of ``settings`` (JSON-able) and the bytes of the files ``paths``: what
    an output depends on, stored in it so a rerun can tell a finished, current output from a
    stale one."""
    h = hashlib.sha1(json.dumps(settings, sort_keys=True, default=str).encode())
    for path in paths:
        with open(path, 'rb') as fh:
            for block in iter(lambda: fh.read(1 << 20), b''):
                h.update(block)
    return h.hexdigest()[:16]
