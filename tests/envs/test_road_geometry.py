import gymnasium
import numpy as np
import pytest

from envs.experts import run_reference
from envs.road.tracks import make_track
from envs.road.world import DRAG_PER_S, EgoCar, RoadWorld


def test_lane_centre_has_zero_lateral_offset_and_is_on_road():
    spec = make_track(3)
    world = RoadWorld(spec)
    for x in (5.0, 40.0, spec.route_end_x_m):
        assert world.lateral_offset_m([x, spec.ego_lane_y_m]) == pytest.approx(0.0, abs=1e-12)
        assert world.on_road([x, spec.ego_lane_y_m])
    assert world.lateral_offset_m([10.0, spec.ego_lane_y_m + 0.8]) == pytest.approx(0.8)
    # beyond the kerb (on the sidewalk, away from any crossing) is off the road
    x_clear = next(x for x in np.arange(5.0, spec.length_m, 1.0) if not spec.in_intersection(x, 3.0))
    assert not world.on_road([x_clear, -(spec.road_half_width_m + 1.0)])


def test_tracks_differ_and_are_reproducible():
    assert make_track(4) == make_track(4)
    layouts = {(round(make_track(i).length_m, 3), len(make_track(i).parked_cars)) for i in range(1, 13)}
    assert len(layouts) == 12
    assert sum(len(make_track(i).intersections_x_m) > 0 for i in range(1, 13)) >= 4


def test_collision_with_parked_car_terminates(road_env):
    env = road_env.unwrapped
    road_env.reset(seed=0)
    car = env.track.parked_cars[0]
    park_y = car.side * (env.track.lane_width_m + env.track.parking_width_m / 2)
    # put the ego 4 m behind the parked car, in the parking lane, heading at it
    env.sim.ego.position[:] = [car.x_m - car.side * (car.length_m / 2 + 4.0), park_y]
    env.sim.ego.heading = 0.0 if car.side < 0 else np.pi
    for _ in range(10):
        _, _, terminated, truncated, info = road_env.step(np.zeros(2, np.float32))
        if terminated:
            break
    assert terminated and info["collision"] and not truncated


def test_collision_pre_filter_gives_highway_env_s_own_verdicts():
    """Checking only the parked cars near the ego crashes exactly where checking every car does."""
    spec = make_track(1)
    rng = np.random.default_rng(0)
    verdicts = []
    for _ in range(300):
        car = spec.parked_cars[int(rng.integers(len(spec.parked_cars)))]
        x = car.x_m + rng.uniform(-6.0, 6.0)
        y = car.side * (spec.lane_width_m + spec.parking_width_m / 2) + rng.uniform(-3.0, 3.0)
        heading, speed = rng.uniform(-np.pi, np.pi), rng.uniform(0.0, 10.0)
        filtered, brute = RoadWorld(spec), RoadWorld(spec)
        filtered.spawn(x, 0.0, heading, speed).position[:] = [x, y]
        filtered.step(0.0, 0.0, 0.15)
        ego = brute.spawn(x, 0.0, heading, speed)
        ego.position[:] = [x, y]
        ego.act({"steering": 0.0, "acceleration": -DRAG_PER_S * speed})  # RoadWorld.step at zero controls
        ego.step(0.15)
        ego.speed = float(np.clip(ego.speed, 0.0, ego.MAX_SPEED))
        for other in brute.road.vehicles + brute.road.objects:
            ego.handle_collisions(other, 0.15)
        verdicts.append((filtered.collided(), bool(ego.crashed)))
    verdicts = np.array(verdicts)
    np.testing.assert_array_equal(verdicts[:, 0], verdicts[:, 1])
    assert 0.1 < verdicts[:, 0].mean() < 0.9  # the poses test both outcomes


def test_leaving_the_road_terminates(road_env):
    env = road_env.unwrapped
    road_env.reset(seed=0)
    spec = env.track
    # a stretch of the right kerb with no parked car or crossing, then turn straight at the sidewalk
    x_gap = next(x for x in np.arange(10.0, spec.length_m - 10.0, 0.5)
                 if not spec.in_intersection(x, 6.0)
                 and all(c.side > 0 or abs(c.x_m - x) > c.length_m / 2 + 4.0 for c in spec.parked_cars)
                 and all(abs(ox - x) > 4.0 for ox, _ in spec.obstacles_xy_m))
    env.sim.ego.position[:] = [x_gap, spec.ego_lane_y_m]
    env.sim.ego.heading = -np.pi / 2
    for _ in range(20):
        _, _, terminated, _, info = road_env.step(np.zeros(2, np.float32))
        if terminated:
            break
    assert terminated and info["offroad"] and not info["collision"]


@pytest.mark.parametrize("world_id", ["voila/Road-01-v0", "voila/Road-07-v0"])
def test_expert_drives_start_to_end_in_lane(world_id):
    env = gymnasium.make(world_id, resolution=16)
    episode = run_reference(env, "expert", seed=1)
    env.close()
    assert not episode.collided
    spec = env.unwrapped.track
    assert episode.poses[-1, 0] >= spec.route_end_x_m
    assert 60 <= len(episode.poses) <= 160  # short episodes keep training budgets feasible
    settled = episode.poses[len(episode.poses) // 3:]
    assert np.max(np.abs(settled[:, 1] - spec.ego_lane_y_m)) < 0.15


def _drive_world_model(env, seed: int, steer) -> str:
    """One episode from the env's own spawn of ``reset(seed)``, then on the world model alone (the env's
    documented ``_sim_*`` hooks; no frames rendered): 'end', 'collision' or 'offroad'. ``steer(env) ->
    action`` is called each step."""
    env.reset(seed=seed)
    base = env.unwrapped
    for _ in range(300):
        base.controls = np.clip(base.controls + np.clip(steer(base), -1, 1) * np.asarray(base.control_step), -1, 1)
        base._sim_step(base.controls.copy(), base.dt_s)
        collision, offroad, route_done = base._sim_status()
        if collision or offroad:
            return "collision" if collision else "offroad"
        if route_done:
            return "end"
    return "time limit"


@pytest.mark.long  # drives every spawn of two tracks
def test_straight_driving_fails_from_every_spawn_and_the_expert_does_not():
    """The paper randomises spawns 'so the agent cannot trivially solve the task by learning to drive
    straight'; the former spawn law let the zero action finish half the episodes
    (results/archive/mismatch-standard-old-spawns/). Every track, 10 spawns each (seed 0 is the
    demonstrator's, whose path is the Hausdorff reference): holding the controls never reaches the route
    end, the scripted expert always does."""
    straight, expert = [], []
    for index in range(1, 13):
        env = gymnasium.make(f"voila/Road-{index:02d}-v0", resolution=16)
        for seed in (*range(5), *range(1000, 1005)):
            straight.append(_drive_world_model(env, seed, lambda base: np.zeros(2)))
            expert.append(_drive_world_model(env, seed, lambda base: base.expert_action(0.0)))
        env.close()
    assert "end" not in straight and {"collision", "offroad"} <= set(straight)  # both sides of the lane
    assert set(expert) == {"end"}


def test_the_whole_car_across_the_centre_line_ends_the_episode(road_env):
    """Drifting into the (empty) oncoming lane is off the car's side of the road, not free driving."""
    env = road_env.unwrapped
    road_env.reset(seed=0)
    spec = env.track
    x_clear = next(x for x in np.arange(10.0, spec.length_m - 10.0, 0.5) if not spec.in_intersection(x, 6.0))
    env.sim.ego.position[:] = [x_clear, spec.ego_lane_y_m + 2.0]  # car straddles the centre line: on
    env.sim.ego.heading = 0.5  # drifting left
    ends = []
    for _ in range(6):
        _, _, terminated, _, info = road_env.step(np.zeros(2, np.float32))
        ends.append(terminated)
        if terminated:
            break
    assert ends[0] is False and ends[-1] is True  # not at once: only when wholly across
    assert info["offroad"] and not info["collision"]
    lateral_m = info["pose"][1] - spec.ego_lane_y_m
    assert lateral_m > spec.lane_width_m / 2 + EgoCar.WIDTH / 2


def test_suboptimal_zigzags_and_random_is_seeded():
    env = gymnasium.make("voila/Road-02-v0", resolution=16)
    zig = run_reference(env, "suboptimal", seed=0)
    lateral = zig.poses[:, 1] - env.unwrapped.track.ego_lane_y_m
    assert lateral.max() > 0.4 and lateral.min() < -0.4
    a = run_reference(env, "random", seed=5, max_steps=15)
    b = run_reference(env, "random", seed=5, max_steps=15)
    c = run_reference(env, "random", seed=6, max_steps=15)
    env.close()
    np.testing.assert_array_equal(a.actions, b.actions)
    assert not np.allclose(a.actions, c.actions[: len(a.actions)])
    with pytest.raises(ValueError, match="expert, suboptimal, random, straight"):
        run_reference(env, "perfect", seed=0)
