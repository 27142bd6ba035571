"""What made a set of labels: recorded in every export of the auto-labeller (the label
sequences' metainfo, ``infos.pkl``, ``det3d_samples``, ``waymo_pred.npz``) and in its report.

:func:`build_provenance` gives a JSON-able dict:

* ``made_by``: ``ctrl_plugin`` and its version, the git commit of the checkout when there is
  one (None for an installed copy);
* ``detector``: its settings, the content key of the files it reads (config + checkpoint,
  DumpResults pickle) and ``simulated_from_gt`` — True for the simulated detector, whose
  boxes are the GT perturbed: such labels are **not** a detector's;
* ``tracker``, ``track_data``, ``postprocess``: the settings as run;
* ``proposals`` and ``refiner``: settings, content keys of the model files, and what each
  model was trained on (its ``<file>.trained_on.json`` when the auto-labeller trained it).
"""
import functools
import json
import os
import subprocess
from typing import Callable, Optional

#: the warning every export and the report carry for labels from GT-derived detections
FROM_GT = ('labels made from detections simulated from the GT (the simulated detector): '
           'not a detector\'s output')


@functools.lru_cache(maxsize=1)
def _project_version() -> tuple:
    from ...version import __version__
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), *['..'] * 4))
    commit = None
    if os.path.exists(os.path.join(root, '.git')):
        try:
            out = subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True,
                                 text=True, timeout=10)
            commit = out.stdout.strip() or None if out.returncode == 0 else None
        except (OSError, subprocess.SubprocessError):
            commit = None
    return __version__, commit


def project_version() -> dict:
    """``dict(package, version, git_commit)``; the commit of the checkout the package was
    imported from (None when it is not a git checkout or git is unavailable); git runs once
    per process."""
    version, commit = _project_version()
    return dict(package='ctrl_plugin', version=version, git_commit=commit)


def trained_on(path: Optional[str]) -> Optional[dict]:
    """The ``<path>.trained_on.json`` record of a model file (None: none or unreadable)."""
    if not path:
        return None
    try:
        with open(path + '.trained_on.json') as fh:
            record = json.load(fh)
    except (OSError, ValueError):
        return None
    return {k: record[k] for k in ('train_root', 'sequences', 'seconds') if k in record}


def build_provenance(settings, file_keys: Callable[..., str]) -> dict:
    """The provenance of labels made with the auto-labeller ``settings``
    (:class:`~.settings.AutoLabelSettings`); ``file_keys(*paths)`` gives the content key of
    files (the labeller's)."""
    det = settings.detector.provenance(file_keys)
    prop = settings.proposals.to_dict()
    if prop.get('rescorer'):
        prop['rescorer_key'] = file_keys(prop['rescorer'])
        prop['rescorer_trained_on'] = trained_on(prop['rescorer'])
    ref = settings.refiner
    if ref is not None:
        ref = dict(ref.to_dict(), config_key=file_keys(ref.config),
                   checkpoint_key=file_keys(ref.checkpoint),
                   trained_on=trained_on(ref.checkpoint))
    out = dict(made_by=project_version(), detector=det, tracker=settings.tracker,
               proposals=prop, track_data=settings.track_data, refiner=ref,
               postprocess=list(settings.postprocess))
    return json.loads(json.dumps(out, default=str))  # plain JSON types only


def _refined_classes(ref: Optional[dict]) -> str:
    """`` for …`` naming the refined classes when the refiner is limited to some."""
    if not ref or not ref.get('classes'):
        return ''
    return f" for {', '.join(ref['classes'])} (every other class: its proposals)"


def headline(prov: dict) -> str:
    """One line for the report: detector, refiner, version (and the GT warning)."""
    det = prov['detector']
    what = det['type'] + (f" ({det['config']} @ {det.get('checkpoint')})"
                          if det.get('config') else '')
    ref = prov['refiner']
    made = prov['made_by']
    text = (f"Made by {made['package']} {made['version']}"
            f"{' @ ' + made['git_commit'][:12] if made.get('git_commit') else ''}; detector "
            f"{what}; refiner {'none' if ref is None else ref['config']}"
            f"{_refined_classes(ref)}.")
    return (f'**Warning: {FROM_GT}.** ' + text) if det.get('simulated_from_gt') else text
