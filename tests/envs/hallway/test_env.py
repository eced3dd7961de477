"""Hallway envs: expert laps, termination, seeding, rigs, lidar beside the camera, env checkers."""

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import envs  # noqa: F401  (registers the worlds)
from core.trajectory import hausdorff_m
from envs import registry
from envs.experts import run_reference
from envs.hallway.route import signed_area_m2

HALLWAY_IDS = ["voila/Hallway-v0", "voila/Hallway-Perturbed-v0", "voila/Hallway-OtherFloor-v0"]


def test_registered_with_splits_and_rigs():
    assert registry.world_ids(domain="hallway") == HALLWAY_IDS
    assert registry.world_ids(domain="hallway", split="train") == ["voila/Hallway-v0"]
    for world_id in HALLWAY_IDS:
        info = registry.get_world(world_id)
        assert (info.imitator_rig, info.demonstrator_rig) == ("robot", "human")
    robot, human = (registry.get_rig("voila/Hallway-v0", r) for r in ("robot", "human"))
    assert robot.height_m == pytest.approx(0.24) and human.height_m == pytest.approx(1.22)
    assert human.fov_deg > robot.fov_deg and human.handheld and not robot.handheld


@pytest.mark.parametrize("world_id", HALLWAY_IDS)
def test_expert_completes_a_clockwise_lap_without_collision(world_id):
    env = gymnasium.make(world_id, rig="robot", resolution=16)
    try:
        episode = run_reference(env, "expert", seed=3)
        base = env.unwrapped
        route = base.floor.route
        assert not episode.collided
        assert base._sim_status()[2], "the episode should end because the lap is done"
        assert 150 <= len(episode.poses) - 1 <= 250
        area = signed_area_m2(episode.poses[:, :2])
        assert area < 0, "clockwise path has negative signed area"
        # the driven loop encloses about the same area as the centre line (corners are cut a little)
        assert abs(area) == pytest.approx(abs(signed_area_m2(route.vertices)), rel=0.1)
        assert max(route.distance_m(p) for p in episode.poses[:, :2]) < 0.5
    finally:
        env.close()


@pytest.mark.parametrize("world_id", ["voila/Hallway-v0", "voila/Hallway-Perturbed-v0"])
def test_suboptimal_zigzag_is_collision_free_and_scores_worse_than_another_expert_run(world_id):
    env = gymnasium.make(world_id, rig="robot", resolution=16)
    try:
        reference = run_reference(env, "expert", seed=0).poses[:, :2]
        other_expert = run_reference(env, "expert", seed=1).poses[:, :2]
        zigzag = run_reference(env, "suboptimal", seed=1)
        assert not zigzag.collided and env.unwrapped._sim_status()[2], "the zig-zag completes the lap"
        route = env.unwrapped.floor.route
        assert max(abs(route.project(p)[1]) for p in zigzag.poses[:, :2]) > 0.45  # it really weaves
        # Table I's context rows: the zig-zag is clearly further from the expert than seed-to-seed spread
        assert hausdorff_m(zigzag.poses[:, :2], reference) > 1.5 * hausdorff_m(other_expert, reference)
    finally:
        env.close()


def test_reset_is_seeded_near_the_start():
    env = gymnasium.make("voila/Hallway-v0", rig="robot", resolution=16)
    try:
        poses = [env.reset(seed=s)[1]["pose"] for s in (1, 1, 2)]
        np.testing.assert_array_equal(poses[0], poses[1])
        assert not np.allclose(poses[0], poses[2])
        start = np.array(env.unwrapped.floor.start_pose)
        assert np.linalg.norm(poses[2][:2] - start[:2]) < 0.5 and abs(poses[2][2] - start[2]) < 0.2
    finally:
        env.close()


def test_driving_into_a_wall_terminates_with_collision():
    env = gymnasium.make("voila/Hallway-v0", rig="robot", resolution=16)
    try:
        env.reset(seed=0)
        base = env.unwrapped
        x, y, _ = base.floor.start_pose
        base.pose = np.array([x, y, math.pi])  # the west corridor's outer wall is 1.1 m to the west
        for _ in range(20):
            _, _, terminated, truncated, info = env.step(np.array([0.0, 1.0], np.float32))
            if terminated:
                break
        assert terminated and info["collision"] and not truncated
        assert info["pose"][0] > x - 1.1 + 0.25 - 1e-6  # stopped before the wall face
    finally:
        env.close()


def test_entering_a_side_corridor_terminates_off_loop():
    env = gymnasium.make("voila/Hallway-v0", rig="robot", resolution=16)
    try:
        env.reset(seed=0)
        base = env.unwrapped
        base.pose = np.array([8.0, 9.0 + 1.6, math.pi / 2])  # inside the north stub at x = 8 m, facing north
        _, _, terminated, _, info = env.step(np.zeros(2, np.float32))
        assert terminated and info["offroad"] and not info["collision"]
    finally:
        env.close()


def test_lidar_and_camera_in_one_step():
    env = gymnasium.make("voila/Hallway-v0", rig="robot", resolution=32, lidar=True, reward_resolution=48)
    try:
        obs, info = env.reset(seed=0)
        obs, _, _, _, info = env.step(env.unwrapped.expert_action())
        assert obs["image"].shape == (32, 32, 3) and obs["image"].dtype == np.uint8
        assert info["reward_frame"].shape == (48, 48, 3)
        config = env.unwrapped.lidar_config
        scan = obs["lidar"]
        assert scan.shape == (config.n_beams,) and scan.dtype == np.float32
        assert env.observation_space.contains(obs)
        # in a 2.2 m corridor the nearest wall is within ~1.1 m (+ the spawn offset) to one side
        assert scan.min() < 1.4
        assert obs["image"].std() > 5  # a textured view, not a blank frame
    finally:
        env.close()


def test_human_rig_sways_and_robot_rig_does_not():
    env = gymnasium.make("voila/Hallway-v0", rig="robot", resolution=32)
    try:
        env.reset(seed=0)
        base = env.unwrapped
        pose = base.floor.start_pose
        robot_a, robot_b = (base.render_pose(pose, rig="robot", time_s=t) for t in (0.0, 0.3))
        human_a, human_b = (base.render_pose(pose, rig="human", time_s=t) for t in (0.0, 0.3))
        np.testing.assert_array_equal(robot_a, robot_b)
        assert np.abs(human_a.astype(int) - human_b.astype(int)).mean() > 1.0
        assert np.abs(human_a.astype(int) - robot_a.astype(int)).mean() > 10.0  # 1 m higher, another view
    finally:
        env.close()


def test_unknown_variant_is_a_clear_error():
    from envs.hallway.env import HallwayEnv

    with pytest.raises(ValueError, match="unknown hallway variant 'roof'"):
        HallwayEnv("voila/Hallway-v0", variant="roof")


@pytest.mark.parametrize("lidar", [False, True])
def test_env_checkers(lidar):
    env = gymnasium.make("voila/Hallway-Perturbed-v0", rig="human", resolution=24, lidar=lidar)
    try:
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)
    finally:
        env.close()


def test_lidar_config_override_and_bad_key():
    env = gymnasium.make("voila/Hallway-v0", rig="robot", resolution=16, lidar=True,
                         lidar_config={"n_beams": 181, "range_max_m": 20.0})
    try:
        obs, _ = env.reset(seed=0)
        assert obs["lidar"].shape == (181,) and env.observation_space["lidar"].high.max() == pytest.approx(20.0)
    finally:
        env.close()
    from core.config import ConfigError

    with pytest.raises(ConfigError, match="unknown config key 'n_beam'"):
        gymnasium.make("voila/Hallway-v0", lidar=True, lidar_config={"n_beam": 10})
