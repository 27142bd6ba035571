"""Loading a config the way the mmdet3d tools do (shared by ``tools/train.py`` and
``tools/test.py``)."""
import os.path as osp
from typing import Optional

from mmengine.config import Config


def load_config(path: str, *, work_dir: Optional[str] = None,
                cfg_options: Optional[dict] = None, launcher: str = 'none') -> Config:
    """``Config.fromfile(path)`` with the launcher set, ``cfg_options`` merged and the work
    dir resolved (``work_dir``, else the config's, else ``./work_dirs/<config name>``)."""
    cfg = Config.fromfile(path)
    cfg.launcher = launcher
    if cfg_options is not None:
        cfg.merge_from_dict(cfg_options)
    if work_dir is not None:
        cfg.work_dir = work_dir
    elif cfg.get('work_dir', None) is None:
        cfg.work_dir = osp.join('./work_dirs', osp.splitext(osp.basename(path))[0])
    return cfg
