"""Top-level keys of a config that nothing reads: a misspelt ``randomnes=dict(seed=1)`` would
otherwise be ignored in silence (the run takes seed 0).

A key is **known** when mmengine's Runner takes it (its constructor's arguments and the few
keys ``Runner.from_cfg`` and the mmdet3d tools read), when this project reads it or one of
its configs declares it (:data:`PROJECT_KEYS`; a test keeps it in step with ``configs/``), or
when one of the config's ``_base_`` files (``mmdet3d::`` ones included) declares it — so a
config inheriting mmdet3d's model zoo may use that zoo's variables. Everything else defined
at the top of the config file, or given as ``--cfg-options KEY.…``, is reported with the
nearest known key. Pure file reading (``ast``): no config is executed here.
"""
import ast
import difflib
import functools
import inspect
import os
import warnings
from typing import Iterable, List, NamedTuple, Optional, Set

# keys Runner.from_cfg / the mmdet3d tools read beyond the Runner's constructor arguments
_MMENGINE_EXTRA = ('_base_', 'custom_imports', 'default_scope', 'model_wrapper_cfg',
                   'tta_model', 'tta_pipeline', 'auto_scale_lr', 'launcher', 'filename',
                   'work_dir', 'resume', 'load_from', 'cfg', 'compile', 'strategy')

# what ctrl_plugin's tools read (the auto-labeller's sections) and what its configs declare
# (geometry and schedule variables written once at the top of a config)
PROJECT_KEYS = frozenset((
    # the auto-labeller (configs/autolabel/)
    'detector', 'tracker', 'proposals', 'track_data', 'refiner', 'postprocess', 'report',
    'export',
    'models', 'fsd_checkpoint', 'score_fusion',
    # datasets, pipelines, geometry
    'backend_args', 'batch_size', 'bev_cells', 'class_names', 'data_range', 'data_root',
    'dataset_type', 'feature_columns', 'frame_dropout', 'frame_interval', 'load_dim',
    'low_observed_keep', 'max_points_per_track', 'meta_keys', 'metainfo',
    'min_train_observed', 'neighbour_offsets', 'point_channels', 'point_cloud_range',
    'point_columns', 'repeat_factors', 'tanh_dims', 'test_pipeline', 'train_manifest',
    'train_pipeline', 'train_root', 'use_dim', 'val_manifest', 'val_root', 'val_seq_root',
    'voxel_size', 'waymo_feature_columns',
    # schedule and test-time augmentation
    'lr', 'max_epochs', 'max_iters', 'tta_collate_fn', 'tta_flips', 'tta_rotations'))


class UnknownKey(NamedTuple):
    """A top-level key nothing reads: ``name``, the ``nearest`` known key (None: none close),
    ``origin`` (the config file or ``'--cfg-options'``)."""

    name: str
    nearest: Optional[str]
    origin: str


class ConfigKeyWarning(UserWarning):
    """A config's top-level key that neither mmengine nor ctrl_plugin reads."""


def mmengine_keys() -> Set[str]:
    """The Runner's constructor arguments plus the keys its ``from_cfg`` and the tools read."""
    from mmengine.runner import Runner
    params = set(inspect.signature(Runner.__init__).parameters) - {'self'}
    return params | set(_MMENGINE_EXTRA)


@functools.lru_cache(maxsize=256)
def _top_level(path: str) -> tuple:
    """The top-level statements of the config file ``path`` (parsed once per process; empty
    when the file cannot be read or parsed: mmengine reports that itself)."""
    try:
        with open(path, encoding='utf-8') as fh:
            return tuple(ast.parse(fh.read(), filename=path).body)
    except (OSError, SyntaxError, ValueError):
        return ()


def declared_keys(path: str) -> List[str]:
    """Names assigned at the top level of the config file ``path`` (its own, not its bases),
    in file order; ``[]`` when the file cannot be parsed."""
    names = []
    for node in _top_level(path):
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if \
            isinstance(node, (ast.AnnAssign, ast.AugAssign)) else []
        for target in targets:
            for t in (target.elts if isinstance(target, ast.Tuple) else [target]):
                if isinstance(t, ast.Name) and t.id not in names:
                    names.append(t.id)
    return names


def _base_files(path: str) -> List[str]:
    """The ``_base_`` files of ``path`` as paths (``mmdet3d::dir/file.py`` resolved in the
    installed package's configs; other scopes and unresolvable entries are skipped)."""
    bases: List[str] = []
    for node in _top_level(path):
        if (isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == '_base_'
                                                 for t in node.targets)):
            try:
                value = ast.literal_eval(node.value)
            except ValueError:
                continue
            bases += [value] if isinstance(value, str) else [v for v in value
                                                             if isinstance(v, str)]
    out = []
    for base in bases:
        if '::' in base:
            scope, rel = base.split('::', 1)
            try:
                pkg = __import__(scope)
            except ImportError:
                continue
            base = os.path.join(os.path.dirname(pkg.__file__), '.mim', 'configs', rel)
        else:
            base = os.path.join(os.path.dirname(os.path.abspath(path)), base)
        if os.path.isfile(base):
            out.append(base)
    return out


def inherited_keys(path: str, _seen: Optional[Set[str]] = None) -> Set[str]:
    """Every key declared by the ``_base_`` files of ``path``, recursively."""
    seen = set() if _seen is None else _seen
    keys: Set[str] = set()
    for base in _base_files(path):
        real = os.path.realpath(base)
        if real in seen:
            continue
        seen.add(real)
        keys |= set(declared_keys(base)) | inherited_keys(base, seen)
    return keys


def unknown_keys(path: str, cfg_options: Iterable[str] = ()) -> List[UnknownKey]:
    """The top-level keys of the config ``path`` and of ``cfg_options`` (dotted option keys;
    their first part counts) that nothing reads, each with its nearest known key."""
    known = mmengine_keys() | PROJECT_KEYS | inherited_keys(path)
    found = []
    candidates = [(k, path) for k in declared_keys(path)]
    candidates += [(k.split('.', 1)[0], '--cfg-options') for k in cfg_options]
    for name, origin in candidates:
        if name in known or name.startswith('_') or any(u.name == name for u in found):
            continue
        close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
        found.append(UnknownKey(name, close[0] if close else None, origin))
    return found


def warn_unknown_keys(path: str, cfg_options: Iterable[str] = ()) -> List[UnknownKey]:
    """:func:`unknown_keys`, each reported as a :class:`ConfigKeyWarning` naming the key, where
    it was given and the nearest known key; returns them."""
    found = unknown_keys(path, cfg_options)
    for u in found:
        hint = f"; did you mean '{u.nearest}'?" if u.nearest else ''
        warnings.warn(f"{u.origin}: top-level key '{u.name}' is not read by mmengine or "
                      f'ctrl_plugin and is ignored{hint}', ConfigKeyWarning, stacklevel=2)
    return found
