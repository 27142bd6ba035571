"""Synthetic sequences in the project's format: scenario → LiDAR scans + GT, per frame.

``generate_frames(seed)`` yields :class:`~ctrl_plugin.sequences.FrameData` (ego-frame points
``x, y, z, intensity, ring`` and GT boxes of every active agent within ``gt_range`` metres,
with ``num_lidar_pts`` = returns inside the box, as Waymo counts them). ``generate_split`` writes
whole presets with a progress bar, skipping sequences already on disk (the cache).

Presets (the seeds of all splits are disjoint; val is for choosing, test is run once per
finished change and reported, train seeds alone are used for tuning):

* ``tiny``: 1 train + 1 val sequence × 20 frames, few agents — for tests (seconds).
* ``bench``: 8 train + 4 val + 4 test sequences × 200 frames — the benchmark (vehicles keep
  their distance: :attr:`~.world.WorldConfig.car_following`).
* ``bench_v2``: ``bench`` without car following (the world of the detector-v2 numbers).
* ``bench_crossing``: the bench world plus fast road-crossing cyclists (val and test).
* ``bench_fast``: fast traffic (overtaking lane 20–40 m/s, oncoming 18–26 m/s; val and
  test; :attr:`~.world.WorldConfig.fast_traffic`).
* ``bench_v1``: ``bench`` with the first world (clutter reflectivity one constant
  per kind: intensity alone told clutter from agents), to reproduce the v1 numbers.
"""
import math
import os
from dataclasses import dataclass, field, replace
from typing import Dict, Iterator, List, Optional

import numpy as np

from ..geometry import count_points_in_boxes, world_to_ego_boxes
from ..sequences.sequence_format import (
    INFO_FILE,
    FrameData,
    list_sequences,
    read_sequence,
    write_sequence,
)
from ..structures import DEFAULT_CLASSES, GTInstances
from . import shapes
from .lidar import LidarConfig, scan
from .scene import WorldConfig
from .world import World

POINT_COLUMNS = ['x', 'y', 'z', 'intensity', 'ring']
CLASSES = DEFAULT_CLASSES


@dataclass
class SynthConfig:
    """A synthetic data set: world and sensor models, GT range and the split seeds."""

    world: WorldConfig = field(default_factory=WorldConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    gt_range: float = 75.0
    scene_range: float = 85.0
    ground_tile: float = 10.0
    ground_step: float = 2.0
    splits: Dict[str, List[int]] = field(default_factory=dict)


BENCH_SPLITS = {'train': list(range(1, 9)), 'val': [1001, 1002, 1003, 1004],
                'test': [2001, 2002, 2003, 2004]}
PRESETS: Dict[str, SynthConfig] = {
    'tiny': SynthConfig(world=WorldConfig(num_frames=20, num_moving_cars=8, num_parked_cars=6,
                                          num_pedestrians=6, num_cyclists=3, num_poles=10,
                                          num_walls=4, num_blobs=8),
                        lidar=LidarConfig(azimuth_steps=1000),
                        splits={'train': [0], 'val': [1000]}),
    'bench': SynthConfig(world=WorldConfig(car_following=True), splits=dict(BENCH_SPLITS)),
    # the bench world plus 12 fast road-crossing cyclists per sequence, same seeds
    'bench_crossing': SynthConfig(world=WorldConfig(num_fast_crossers=12, car_following=True),
                                  splits={k: v for k, v in BENCH_SPLITS.items() if k != 'train'}),
    # fast traffic: overtaking lane 20–40 m/s, oncoming 18–26 m/s, the ego at 8–14 m/s and
    # never stopping; more moving cars (they pass through the sensor range quickly); no car
    # turns off (a turn would cross the fast lane)
    'bench_fast': SynthConfig(world=WorldConfig(car_following=True, fast_traffic=True,
                                                ego_speed=(8.0, 14.0), stop_prob=0.0,
                                                num_moving_cars=48, turning_fraction=0.0),
                              splits={k: v for k, v in BENCH_SPLITS.items() if k != 'train'}),
    # the bench world before car following (cars of one lane drive through each other)
    'bench_v2': SynthConfig(splits=dict(BENCH_SPLITS)),
    # the first world (clutter reflectivity one constant per kind), same seeds
    'bench_v1': SynthConfig(world=WorldConfig(clutter_reflectivity=None),
                            splits=dict(BENCH_SPLITS)),
}


class _Ground:
    """World ground mesh cut into square tiles, built lazily and cached."""

    def __init__(self, world: World, tile: float, step: float) -> None:
        self.world, self.tile, self.step = world, tile, step
        self.cache = {}
        n = int(round(tile / step)) + 1
        g = np.arange(n)
        i, j = np.meshgrid(g[:-1], g[:-1], indexing='ij')
        a = (i * n + j).ravel()
        self.tris = np.concatenate([np.stack([a, a + n, a + n + 1], 1),
                                    np.stack([a, a + n + 1, a + 1], 1)]).astype(np.int32)
        self.n = n

    def mesh(self, centre: np.ndarray, radius: float):
        """Vertices and triangles of the tiles within ``radius`` of ``centre``."""
        t = self.tile
        lo = np.floor((centre - radius) / t).astype(int)
        hi = np.floor((centre + radius) / t).astype(int)
        verts, tris, offset = [], [], 0
        for ti in range(lo[0], hi[0] + 1):
            for tj in range(lo[1], hi[1] + 1):
                cx, cy = (ti + 0.5) * t, (tj + 0.5) * t
                if math.hypot(cx - centre[0], cy - centre[1]) > radius + t:
                    continue
                key = (ti, tj)
                if key not in self.cache:
                    lin = np.linspace(0.0, t, self.n)
                    gx, gy = np.meshgrid(ti * t + lin, tj * t + lin, indexing='ij')
                    gz = self.world.ground_z(gx, gy)
                    self.cache[key] = np.stack([gx, gy, gz], -1).reshape(-1, 3)
                verts.append(self.cache[key])
                tris.append(self.tris + offset)
                offset += self.n * self.n
        return np.concatenate(verts), np.concatenate(tris)


def generate_frames(seed: int, cfg: Optional[SynthConfig] = None) -> Iterator[FrameData]:
    """Yield the frames of the sequence of ``seed`` (deterministic)."""
    cfg = cfg or SynthConfig()
    world = World(seed, cfg.world)
    rng = np.random.default_rng(seed + 7919)
    ground = _Ground(world, cfg.ground_tile, cfg.ground_step)
    directions = cfg.lidar.directions()
    static_meshes = [(o, shapes.place(o.mesh, o.x, o.y, float(world.ground_z(o.x, o.y)), o.yaw))
                     for o in world.statics]
    static_xy = np.array([[o.x, o.y] for o in world.statics]).reshape(-1, 2)
    for i in range(cfg.world.num_frames):
        pose = world.ego_pose(i)
        ego_xy = pose[:2, 3]
        near_static = np.flatnonzero(np.hypot(*(static_xy - ego_xy).T) < cfg.scene_range)
        objects = [(static_meshes[k][1], static_meshes[k][0].mesh.triangles,
                    static_meshes[k][0].reflectivity) for k in near_static]
        agents, boxes_world = [], []
        for agent in world.agents:
            if not agent.active[i]:
                continue
            x, y, yaw = float(agent.x[i]), float(agent.y[i]), float(agent.yaw[i])
            dist = math.hypot(x - ego_xy[0], y - ego_xy[1])
            if dist > cfg.scene_range:
                continue
            z = float(world.ground_z(x, y))
            objects.append((shapes.place(agent.mesh, x, y, z, yaw), agent.mesh.triangles,
                            agent.reflectivity))
            agents.append((agent, dist))
            boxes_world.append([x, y, z, *agent.size, yaw])
        sc = scan(cfg.lidar, pose, ground.mesh(ego_xy, cfg.scene_range), objects, rng,
                  directions)
        keep = [k for k, (_, dist) in enumerate(agents) if dist <= cfg.gt_range]
        boxes = world_to_ego_boxes(np.asarray(boxes_world, np.float64).reshape(-1, 7), pose)
        boxes = boxes[keep]
        gt = GTInstances(boxes, [agents[k][0].label for k in keep],
                         [agents[k][0].track_id for k in keep],
                         count_points_in_boxes(sc.points, boxes))
        yield FrameData(i * cfg.world.dt, pose, sc.points, gt, i)


#: WorldConfig fields added after sequences were cached: at these values they are left out of
#: :func:`config_hash`, so the cached worlds stay valid (the world is the same)
_HASH_NEUTRAL_DEFAULTS = {'num_fast_crossers': 0, 'car_following': False,
                          'fast_traffic': False}


def config_hash(cfg: SynthConfig) -> str:
    """Short hash of everything that shapes a sequence (world, sensor, ranges; not the
    split lists): a cached sequence with another hash is out of date."""
    import hashlib
    key = repr((cfg.world, cfg.lidar, cfg.gt_range, cfg.scene_range, cfg.ground_tile,
                cfg.ground_step))
    for name, default in _HASH_NEUTRAL_DEFAULTS.items():  # fields added later, at default
        if getattr(cfg.world, name) == default:
            key = key.replace(f', {name}={default!r}', '', 1)
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def sequence_up_to_date(path: str, cfg: SynthConfig) -> bool:
    """Whether the sequence at ``path`` exists and was made with ``cfg`` (its recorded
    ``synth_config_hash`` equals :func:`config_hash` of ``cfg``)."""
    if not os.path.isfile(os.path.join(path, INFO_FILE)):
        return False
    try:
        return read_sequence(path).metainfo.get('synth_config_hash') == config_hash(cfg)
    except (OSError, ValueError):
        return False


def preset_config(preset: str, num_frames: Optional[int] = None) -> SynthConfig:
    """The configuration of ``preset``, with ``num_frames`` frames per sequence if given."""
    if preset not in PRESETS:
        raise ValueError(f'unknown preset {preset!r}; choose from {sorted(PRESETS)}')
    cfg = PRESETS[preset]
    if num_frames is not None:
        cfg = replace(cfg, world=replace(cfg.world, num_frames=num_frames))
    return cfg


def sequence_name(seed: int) -> str:
    """Directory name of the sequence of ``seed``."""
    return f'synth_{seed:05d}'


def generate_split(out_root: str, preset: str = 'bench', splits: Optional[List[str]] = None,
                   overwrite: bool = False, num_frames: Optional[int] = None,
                   progress: bool = True, seeds: Optional[List[int]] = None
                   ) -> Dict[str, List[str]]:
    """Write a preset's splits to ``out_root/<preset>/<split>/<sequence>``; sequences already
    there are kept (the cache) unless ``overwrite`` or they were made with another
    configuration (their ``synth_config_hash`` differs: regenerated, with a message);
    ``seeds`` restricts to those seeds. Returns ``{split: [sequence dirs]}``."""
    cfg = preset_config(preset, num_frames)
    out = {}
    want = config_hash(cfg)
    for split in splits or list(cfg.splits):
        root = os.path.join(out_root, preset, split)
        existing = set(list_sequences(root)) if os.path.isdir(root) else set()
        out[split] = []
        for seed in cfg.splits[split]:
            if seeds is not None and seed not in seeds:
                continue
            name = sequence_name(seed)
            path = os.path.join(root, name)
            out[split].append(path)
            if name in existing and not overwrite:
                if sequence_up_to_date(path, cfg):
                    continue
                print(f'{preset}/{split}/{name}: made with another configuration, '
                      'generating it again')
            frames = generate_frames(seed, cfg)
            if progress:
                frames = _progress(frames, cfg.world.num_frames, f'{preset}/{split}/{name}')
            write_sequence(root, name, frames, dict(
                classes=list(CLASSES), point_columns=POINT_COLUMNS, source='synthetic',
                seed=seed, preset=preset, synth_config_hash=want))
    return out


def _progress(frames, total: int, label: str):
    from mmengine.utils import ProgressBar
    print(label)
    bar = ProgressBar(total)
    for f in frames:
        yield f
        bar.update()
    print()
