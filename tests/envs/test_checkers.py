"""Registry-driven: every registered world (road and hallway) passes both env checkers and is deterministic."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from envs import registry

WORLD_IDS = registry.world_ids()


@pytest.mark.parametrize("world_id", WORLD_IDS)
def test_env_checkers(world_id):
    env = gymnasium.make(world_id, resolution=16)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # SB3 suggests image transposes for small frames; not an error
            gym_check_env(env.unwrapped, skip_render_check=True)
            sb3_check_env(env.unwrapped, warn=False)
    finally:
        env.close()


def _rollout(env, seed, n=6):
    obs, info = env.reset(seed=seed)
    frames, poses = [obs], [info["pose"]]
    for k in range(n):
        obs, _, terminated, truncated, info = env.step(np.array([0.6 * np.sin(k), 0.3], np.float32))
        frames.append(obs)
        poses.append(info["pose"])
        if terminated or truncated:
            break
    return np.stack(frames), np.stack(poses)


@pytest.mark.parametrize("world_id", WORLD_IDS)
def test_reset_step_determinism(world_id):
    """One env, as a learner uses it: a reset with a seed replays the episode whatever came before it
    (a fresh process against committed digests is the golden worlds test)."""
    env = gymnasium.make(world_id, resolution=16)
    try:
        frames_a, poses_a = _rollout(env, seed=3)
        _, poses_c = _rollout(env, seed=4)
        frames_b, poses_b = _rollout(env, seed=3)
    finally:
        env.close()
    np.testing.assert_array_equal(frames_a, frames_b)
    np.testing.assert_array_equal(poses_a, poses_b)
    assert not np.allclose(poses_a[0], poses_c[0]), "a different seed must give a different spawn"


@pytest.mark.parametrize("world_id", WORLD_IDS)
def test_info_keys_and_spaces(world_id):
    env = gymnasium.make(world_id, resolution=16, reward_resolution=24, render_mode="rgb_array")
    try:
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        obs, _, _, _, info = env.step(env.action_space.sample())
        for key in ("pose", "speed_mps", "collision", "offroad", "progress_m", "frame_index"):
            assert key in info, key
        assert info["pose"].shape == (3,) and info["pose"].dtype == np.float64
        assert info["frame_index"] == 1
        assert info["reward_frame"].shape == (24, 24, 3)
        assert env.render().shape == (16, 16, 3)
        route = env.unwrapped.reference_route_xy()
        assert route.ndim == 2 and route.shape[1] == 2 and len(route) > 10
        action = env.unwrapped.expert_action()
        assert env.action_space.contains(np.asarray(action, np.float32))
    finally:
        env.close()
