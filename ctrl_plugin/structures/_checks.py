"""Validation helpers shared by the structures: each error names the offending field."""
import numpy as np


def as_array(value, dtype, field: str, ndim: int) -> np.ndarray:
    """``np.asarray(value, dtype)`` with a ``ValueError`` naming ``field`` on failure/bad ndim."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as err:
        raise ValueError(f'{field}: cannot convert to {np.dtype(dtype).name}: {err}') from None
    if arr.ndim != ndim:
        raise ValueError(f'{field}: expected {ndim} dimension(s), got shape {arr.shape}')
    return arr


def check_boxes(boxes, field: str) -> np.ndarray:
    """Return ``boxes`` as float64 ``(N, 7)``; finite values and positive sizes required."""
    if np.size(boxes) == 0:
        return np.zeros((0, 7), dtype=np.float64)
    arr = as_array(boxes, np.float64, field, 2)
    if arr.shape[1] != 7:
        raise ValueError(f'{field}: expected (N, 7) boxes (x, y, z, l, w, h, yaw), '
                         f'got shape {arr.shape}')
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(f'{field}: row {int(np.flatnonzero(bad)[0])} has NaN or inf values')
    small = (arr[:, 3:6] <= 0).any(axis=1)
    if small.any():
        row = int(np.flatnonzero(small)[0])
        raise ValueError(f'{field}: row {row} has a non-positive size l, w, h = '
                         f'{arr[row, 3:6].tolist()}')
    return arr


def check_length(arr: np.ndarray, n: int, field: str) -> np.ndarray:
    """Raise unless ``len(arr) == n``."""
    if arr.shape[0] != n:
        raise ValueError(f'{field}: expected {n} entries, got {arr.shape[0]}')
    return arr


def check_finite(arr: np.ndarray, field: str) -> np.ndarray:
    """Raise unless every value of ``arr`` is finite."""
    if not np.isfinite(arr).all():
        raise ValueError(f'{field}: contains NaN or inf values')
    return arr


def check_strictly_increasing(arr: np.ndarray, field: str) -> np.ndarray:
    """Raise unless ``arr`` is sorted and has no repeated value."""
    if arr.size > 1 and not (np.diff(arr) > 0).all():
        pos = int(np.flatnonzero(np.diff(arr) <= 0)[0])
        raise ValueError(f'{field}: must be strictly increasing (sorted, unique); entry '
                         f'{pos + 1} ({arr[pos + 1]}) follows {arr[pos]}')
    return arr


def as_labels(value, field: str) -> np.ndarray:
    """Class indices as int64 ``(N,)``: integral (a float label like 1.7 is refused, not
    truncated) and ``>= 0``."""
    raw = np.asarray(value)
    if raw.dtype.kind == 'f':
        if not np.isfinite(raw).all() or (raw != np.round(raw)).any():
            raise ValueError(f'{field}: class indices must be integers, got {raw[:5].tolist()}')
    elif raw.dtype.kind not in 'iub' and raw.size:
        raise ValueError(f'{field}: class indices must be integers, got dtype {raw.dtype}')
    arr = as_array(raw, np.int64, field, 1)
    if (arr < 0).any():
        raise ValueError(f'{field}: negative class index {int(arr[arr < 0][0])}')
    return arr
