"""Install ``ctrl_plugin``: ``bash tools/install.sh`` builds the full pinned environment."""
from setuptools import find_packages, setup

setup(
    name='ctrl_plugin',
    version='0.1.0',
    description='CTRL (Once Detected, Never Lost) offline 3D detection as an mmdet3d 1.x plugin',
    packages=find_packages(include=['ctrl_plugin', 'ctrl_plugin.*']),
    python_requires='>=3.9',
    install_requires=[
        'mmengine>=0.10,<0.11', 'mmcv>=2.0.0rc4,<2.2.0', 'mmdet>=3.0,<3.4',
        'mmdet3d>=1.1,<1.5', 'filterpy', 'scipy', 'spconv', 'pandas', 'pyarrow', 'tqdm',
        'matplotlib',
    ],
)
