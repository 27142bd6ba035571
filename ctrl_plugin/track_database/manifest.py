"""The track-database manifest of a split (written by
``tools/dataset_converters/create_track_data.py``).

``{"split": str, "sequences": [{"name": str, "file": "<seq>.npz", "tracks": int}, ...],
"meta": {...}}``; ``file`` is relative to the manifest's directory.
"""
import json
import os
from typing import Union


def read_manifest(path: Union[str, os.PathLike]) -> dict:
    """The manifest at ``path``, checked.

    Raises:
        FileNotFoundError: naming the file.
        ValueError: naming the file and the field, for invalid JSON (cause chained), a
            missing ``sequences`` list, or an entry without a string ``name`` / ``file``.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f'manifest {path} does not exist (build it with '
                                'tools/dataset_converters/create_track_data.py)')
    try:
        with open(path) as fh:
            data = json.load(fh)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f'manifest {path}: not valid JSON ({err})') from err
    if not isinstance(data, dict) or not isinstance(data.get('sequences'), list):
        raise ValueError(f'manifest {path}: field "sequences": expected a list of entries')
    for i, entry in enumerate(data['sequences']):
        for key in ('name', 'file'):
            if not isinstance(entry, dict) or not isinstance(entry.get(key), str):
                raise ValueError(f'manifest {path}: sequences[{i}].{key}: missing or not a '
                                 'string')
    return data
