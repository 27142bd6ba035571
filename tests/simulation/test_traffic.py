"""Car following in the synthetic world: vehicles keep their distance."""
import numpy as np
import pytest

from ctrl_plugin.simulation import WORLD_PRESETS, World, WorldConfig
from ctrl_plugin.simulation.traffic import (
    FOLLOW_MIN_GAP,
    Leader,
    follow_leader,
    vehicle_overlaps,
)


def overlap_share(world: World, min_iou: float) -> tuple:
    """(vehicle boxes overlapping another vehicle at BEV IoU > min_iou, all vehicle boxes)."""
    hit, total = 0, 0
    for f in range(world.cfg.num_frames):
        pairs = vehicle_overlaps(world.agents, f, min_iou)
        hit += len({k for p in pairs for k in p})
        total += sum(int(a.label == 0 and a.active[f]) for a in world.agents)
    return hit, total


def test_follower_brakes_behind_a_stopped_car():
    n, dt = 200, 0.1
    lead = Leader(np.full(n, 50.0), np.ones(n, bool), 2.25)  # a car stopped at 50 m
    p, v = follow_leader(0.0, np.full(n, 12.0), dt, lead, 2.25)
    gaps = 50.0 - p - 4.5
    assert gaps.min() >= FOLLOW_MIN_GAP - 1e-9
    assert v[-1] == pytest.approx(0.0, abs=0.05)  # it has come to a stop
    assert np.all(np.diff(p) >= 0)  # never reverses
    # a free lane: the wanted speed
    p_free, v_free = follow_leader(0.0, np.full(n, 12.0), dt, None, 2.25)
    np.testing.assert_allclose(v_free, 12.0)
    assert p_free[-1] == pytest.approx(12.0 * dt * (n - 1))


def test_follower_ignores_a_leader_out_of_its_lane():
    n = 50
    lead = Leader(np.full(n, 5.0), np.zeros(n, bool), 2.25)
    p, _ = follow_leader(0.0, np.full(n, 10.0), 0.1, lead, 2.25)
    assert p[-1] == pytest.approx(49.0)


@pytest.mark.parametrize('seed', [1001, 1002, 1003, 1004])
def test_bench_world_has_no_vehicle_overlaps(seed):
    # the bench val worlds (agents only, no LiDAR): < 0.1 % of the vehicle boxes overlap
    # another vehicle at BEV IoU > 0.1
    world = World(seed, WORLD_PRESETS['bench'].world)
    hit, total = overlap_share(world, 0.1)
    assert total > 5000
    assert hit / total < 0.001


def test_world_without_car_following_has_overlaps():
    # the old world (v2 bench) across the four val seeds: cars drive through each other
    hits = [overlap_share(World(s, WORLD_PRESETS['bench_v2'].world), 0.1) for s in
            (1001, 1002, 1003, 1004)]
    share = sum(h for h, _ in hits) / sum(t for _, t in hits)
    assert share > 0.01


def test_car_following_is_off_by_default_and_deterministic():
    assert WorldConfig().car_following is False
    a = World(7, WorldConfig(car_following=True))
    b = World(7, WorldConfig(car_following=True))
    for x, y in zip(a.agents, b.agents):
        np.testing.assert_array_equal(x.x, y.x)
        np.testing.assert_array_equal(x.active, y.active)


def test_fast_traffic_speeds_and_the_ego_is_never_hit():
    """bench_fast (val seed, 100 frames): the overtaking lane passes the ego at 20–40 m/s,
    the oncoming lanes close in at up to 40 m/s, no vehicle comes within one lane of the ego
    (its own lane is a platoon at its speed) and no two vehicles overlap."""
    from dataclasses import replace

    from ctrl_plugin.simulation import config_hash
    from ctrl_plugin.simulation.traffic import FAST_ONCOMING, FAST_OVERTAKING
    cfg = replace(WORLD_PRESETS['bench_fast'].world, num_frames=100)
    world = World(1001, cfg)
    dt, ego = cfg.dt, world.ego_xy
    speeds = {}
    nearest = np.inf
    for a in world.agents:
        if a.label != 0 or not a.active.any():
            continue
        _, d = world.road.frame_of(a.x[:1], a.y[:1])
        lane = float(np.round(d[0], 2))
        v = np.hypot(np.diff(a.x), np.diff(a.y)) / dt
        speeds.setdefault(lane, []).append(np.median(v))
        nearest = min(nearest, np.hypot(a.x - ego[:, 0], a.y - ego[:, 1])[a.active].min())
    overtaking = np.array(speeds[-5.25])
    oncoming = np.array(speeds[1.75] + speeds[5.25])
    assert np.all((overtaking > FAST_OVERTAKING[0] - 0.5) & (overtaking < FAST_OVERTAKING[1]))
    assert np.all((oncoming > FAST_ONCOMING[0] - 0.5) & (oncoming < FAST_ONCOMING[1] + 0.5))
    # (world-frame speed of a lane off the road centre differs a little on curves)
    np.testing.assert_allclose(speeds[-1.75], world.ego_cruise, atol=0.3)
    assert world.ego_cruise + oncoming.max() <= 40.0 + 0.5  # closing speed of the oncoming
    assert nearest > 3.0
    hit, total = overlap_share(world, 0.1)
    assert total > 1000 and hit == 0
    # the caches of the other presets stay valid: fast_traffic off is left out of the hash
    assert config_hash(WORLD_PRESETS['bench']) == config_hash(replace(
        WORLD_PRESETS['bench'], world=replace(WORLD_PRESETS['bench'].world, fast_traffic=False)))
    assert config_hash(WORLD_PRESETS['bench_fast']) != config_hash(WORLD_PRESETS['bench'])
