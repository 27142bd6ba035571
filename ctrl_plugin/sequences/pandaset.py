"""Read a PandaSet sequence (the repacked layout of ``shared/data/pandaset_002``).

Source layout (see that directory's README): ``points/NN.npz`` (``xyz`` world frame, motion
compensated; ``intensity`` uint8; ``t`` per-point time offset, s), ``poses.npz``
(``world_T_lidar`` (80, 4, 4), ``timestamps`` s), ``cuboids.parquet`` (world-frame boxes with
PandaSet columns), ``frames.json`` (frames that have points).

Conversion into our convention:

* Only frames with a point file are kept; ``frame_idx`` is the position among them and
  ``sample_idx`` the original PandaSet frame number (so gaps show in the timestamps).
* Points go to each frame's ego (LiDAR) frame with ``inv(world_T_lidar)``; columns
  ``x, y, z, intensity (0-255), time_offset (s)``.
* Boxes: ``dimensions.y`` = length, ``dimensions.x`` = width, heading = ``yaw + π/2``, centre z
  → bottom z, then world → ego (heading minus the pose's yaw). Rows with
  ``cuboids.sensor_id == 1`` (the PandarGT copy) are dropped: the points are Pandar64's
  (in sequence 002 every Bicycle row is such a copy, so its Cyclists are motorcycles).
* Labels (:data:`PANDASET_LABEL_MAP`): Car, Pickup Truck, Medium-sized Truck, Semi-truck, Bus,
  Emergency Vehicle, Other Vehicle - Uncommon / Construction Vehicle / Pedicab → ``Car``;
  Pedestrian, Pedestrian with Object → ``Pedestrian``; Bicycle, Motorcycle → ``Cyclist``;
  everything else (cones, signs, towed objects, barriers, animals, …) is dropped.
* ``num_lidar_pts`` is counted with :func:`ctrl_plugin.geometry.count_points_in_boxes` on the
  ego-frame points; ``difficulty`` follows the Waymo rule (≤ 5 points → LEVEL_2).

Data: PandaSet, Scale AI & Hesai Photonics (pandaset.org), CC BY 4.0 + Dataset Terms.
"""
import json
import os
from typing import Iterator, List, Optional, Union

import numpy as np

from ..geometry import count_points_in_boxes, pandaset_to_lidar, world_to_ego_boxes
from ..geometry.transforms import check_pose, invert_pose, transform_points
from ..structures import DEFAULT_CLASSES, GTInstances
from ..utils.io import read_npz
from .sequence_format import FrameData

PANDASET_LABEL_MAP = {
    'Car': 'Car', 'Pickup Truck': 'Car', 'Medium-sized Truck': 'Car', 'Semi-truck': 'Car',
    'Bus': 'Car', 'Emergency Vehicle': 'Car', 'Other Vehicle - Uncommon': 'Car',
    'Other Vehicle - Construction Vehicle': 'Car', 'Other Vehicle - Pedicab': 'Car',
    'Pedestrian': 'Pedestrian', 'Pedestrian with Object': 'Pedestrian',
    'Bicycle': 'Cyclist', 'Motorcycle': 'Cyclist',
}
PANDASET_POINT_COLUMNS = ['x', 'y', 'z', 'intensity', 'time_offset']
PANDASET_ATTRIBUTION = ('PandaSet, Scale AI & Hesai Photonics (pandaset.org), CC BY 4.0 with '
                        'the PandaSet Dataset Terms')


class PandaSetReader:
    """Iterate one PandaSet sequence as ego-frame :class:`FrameData`.

    Args:
        seq_dir: the sequence directory (``points/``, ``poses.npz`` and, for a labelled
            sequence, ``cuboids.parquet``; without it every frame is unlabelled: GT None).
        name: sequence name; default ``pandaset_<dirname suffix>`` (e.g. ``pandaset_002``).

    Raises:
        FileNotFoundError: a required file is missing (named).
        ValueError: a pose is not a rigid transform, a required column is missing (named).
    """

    def __init__(self, seq_dir: Union[str, os.PathLike], name: str = '') -> None:
        self.seq_dir = os.fspath(seq_dir)
        base = os.path.basename(os.path.normpath(self.seq_dir))
        self.name = name or (base if base.startswith('pandaset') else f'pandaset_{base}')
        for rel in ('poses.npz', 'points'):
            if not os.path.exists(os.path.join(self.seq_dir, rel)):
                raise FileNotFoundError(f'PandaSet sequence {self.seq_dir}: missing {rel}')
        poses = read_npz(os.path.join(self.seq_dir, 'poses.npz'),
                         ('world_T_lidar', 'timestamps'), 'PandaSet poses file')
        self.poses = poses['world_T_lidar'].astype(np.float64)
        self.timestamps = poses['timestamps'].astype(np.float64)
        where = f'{self.seq_dir}/poses.npz'
        if self.poses.ndim != 3 or self.poses.shape[1:] != (4, 4):
            raise ValueError(f'{where}: world_T_lidar: expected (F, 4, 4), got '
                             f'{self.poses.shape}')
        if self.timestamps.shape != (len(self.poses),):
            raise ValueError(f'{where}: timestamps: expected ({len(self.poses)},) like '
                             f'world_T_lidar, got {self.timestamps.shape}')
        self.frames: List[int] = self._frames_with_points()
        beyond = [f for f in self.frames if not 0 <= f < len(self.poses)]
        if beyond:
            raise ValueError(f'PandaSet sequence {self.seq_dir}: frame(s) {beyond[:5]} have no '
                             f'pose (poses.npz holds {len(self.poses)})')
        self.classes = DEFAULT_CLASSES
        self.labelled = os.path.exists(os.path.join(self.seq_dir, 'cuboids.parquet'))
        self._cuboids = self._read_cuboids() if self.labelled else None

    def _frames_with_points(self) -> List[int]:
        listing = os.path.join(self.seq_dir, 'frames.json')
        if os.path.isfile(listing):
            try:
                with open(listing) as fh:
                    frames = [int(f) for f in json.load(fh)['frames_with_points']]
            except (ValueError, KeyError, TypeError) as err:
                raise ValueError(f'{listing}: expected JSON {{"frames_with_points": [int, ...]}}'
                                 f': {err!r}') from err
        else:
            frames = sorted(int(f[:-4]) for f in os.listdir(os.path.join(self.seq_dir, 'points'))
                            if f.endswith('.npz'))
        return frames

    def _read_cuboids(self):
        import pandas as pd
        path = os.path.join(self.seq_dir, 'cuboids.parquet')
        try:
            df = pd.read_parquet(path)
        except Exception as err:  # pyarrow raises its own types for a damaged file
            raise ValueError(f'{path}: unreadable parquet file (truncated or corrupt): '
                             f'{err!r}') from err
        needed = ['uuid', 'label', 'yaw', 'frame', 'position.x', 'position.y', 'position.z',
                  'dimensions.x', 'dimensions.y', 'dimensions.z']
        missing = [c for c in needed if c not in df.columns]
        if missing:
            raise ValueError(f'{path}: missing column(s) {missing}')
        if 'cuboids.sensor_id' in df.columns:
            df = df[df['cuboids.sensor_id'] != 1]
        df = df[df['label'].isin(PANDASET_LABEL_MAP)]
        return {int(f): g for f, g in df.groupby('frame')}

    @property
    def metainfo(self) -> dict:
        """Sequence metainfo for :func:`~ctrl_plugin.sequences.write_sequence`."""
        return dict(classes=list(self.classes), point_columns=PANDASET_POINT_COLUMNS,
                    source='pandaset', source_dir=os.path.abspath(self.seq_dir),
                    attribution=PANDASET_ATTRIBUTION, label_map=PANDASET_LABEL_MAP)

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[FrameData]:
        for frame in self.frames:
            yield self.read_frame(frame)

    def read_frame(self, frame: int) -> FrameData:
        """Ego-frame points and GT of PandaSet frame number ``frame``."""
        path = os.path.join(self.seq_dir, 'points', f'{frame:02d}.npz')
        pose = check_pose(self.poses[frame], f'{self.seq_dir}/poses.npz: world_T_lidar[{frame}]')
        raw = read_npz(path, ('xyz', 'intensity', 't'), 'PandaSet point file')
        if not (len(raw['xyz']) == len(raw['intensity']) == len(raw['t'])):
            raise ValueError(f'PandaSet point file {path}: xyz, intensity and t have '
                             f'{len(raw["xyz"])}, {len(raw["intensity"])} and {len(raw["t"])} '
                             'rows')
        world = np.concatenate([raw['xyz'].astype(np.float64),
                                raw['intensity'].astype(np.float64)[:, None],
                                raw['t'].astype(np.float64)[:, None]], axis=1)
        points = transform_points(world, invert_pose(pose)).astype(np.float32)
        return FrameData(float(self.timestamps[frame]), pose, points,
                         self._frame_gt(frame, pose, points), frame)

    def _frame_gt(self, frame: int, pose: np.ndarray, points: np.ndarray
                  ) -> Optional[GTInstances]:
        if self._cuboids is None:  # no cuboids.parquet: an unlabelled sequence
            return None
        df = self._cuboids.get(frame)
        if df is None or len(df) == 0:
            return GTInstances.empty()
        world = pandaset_to_lidar(df[['position.x', 'position.y', 'position.z']].to_numpy(),
                                  df[['dimensions.x', 'dimensions.y', 'dimensions.z']].to_numpy(),
                                  df['yaw'].to_numpy())
        boxes = world_to_ego_boxes(world, pose)
        labels = np.array([self.classes.index(PANDASET_LABEL_MAP[name])
                           for name in df['label']], dtype=np.int64)
        num = count_points_in_boxes(points, boxes)
        return GTInstances(boxes, labels, df['uuid'].astype(str).to_numpy(), num,
                           field=f'pandaset frame {frame}: cuboids')
