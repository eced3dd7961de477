"""Wrappers: reward plumbing, history obs shapes and order, lidar normalisation, world switching."""

import numpy as np
import pytest

from algorithms.common.multiworld import WorldSwitchEnv
from algorithms.common.wrappers import ImitationRewardWrapper, LatentHistoryWrapper, LidarHistoryWrapper
from tests.algorithms.common.conftest import RecordingReward, StandInCameraEnv


class FakeEncoder:
    """latent = (mean R, mean G, mean B) of the frame: easy to check which frame went where."""

    latent_dim = 3
    resolution_px = 32

    def encode_one(self, frame):
        return frame.reshape(-1, 3).mean(0).astype(np.float32)


def test_reward_wrapper_replaces_reward_and_reports_terms():
    reward = RecordingReward()
    env = ImitationRewardWrapper(StandInCameraEnv(), reward)
    obs, _ = env.reset(seed=0)
    obs1, r, terminated, truncated, info = env.step(np.array([0.5, 0.0], np.float32))
    assert r == pytest.approx(obs1[..., 1].mean() / 255.0)
    assert info["reward_terms"]["steer"] == pytest.approx(0.5)
    assert "env_reward" in info and info["reward_done"] is False
    assert reward.calls[0] == ("reset", (32, 32, 3))
    assert reward.calls[1] == ("step", (32, 32, 3), (32, 32, 3), False)


def test_reward_wrapper_reads_reward_frame_and_ors_done():
    reward = RecordingReward()
    env = ImitationRewardWrapper(StandInCameraEnv(reward_resolution=48), reward)
    env.reset(seed=0)
    # steer hard left until the robot leaves the road: env terminated must reach the reward as done
    for _ in range(40):
        _, _, terminated, truncated, info = env.step(np.array([1.0, 1.0], np.float32))
        if terminated or truncated:
            break
    assert terminated
    assert reward.calls[-1][2] == (48, 48, 3)  # the reward saw info["reward_frame"], not the obs
    assert reward.calls[-1][3] is True  # env terminated reached the reward as done


def test_reward_wrapper_rejects_non_reward():
    with pytest.raises(TypeError, match="RewardFunction"):
        ImitationRewardWrapper(StandInCameraEnv(), object())


def test_latent_history_order():
    base = StandInCameraEnv()
    env = LatentHistoryWrapper(base, FakeEncoder())
    assert env.observation_space.shape == (2 * 3 + 2,)
    obs0, _ = env.reset(seed=3)
    z0 = FakeEncoder().encode_one(base._frame())
    np.testing.assert_allclose(obs0, np.concatenate([z0, z0, [0, 0]]), rtol=1e-6)
    a1 = np.array([0.3, -0.2], np.float32)
    obs1, *_ = env.step(a1)
    z1 = FakeEncoder().encode_one(base._frame())
    np.testing.assert_allclose(obs1, np.concatenate([z1, z0, a1]), rtol=1e-6)
    a2 = np.array([-0.7, 0.9], np.float32)
    obs2, *_ = env.step(a2)
    z2 = FakeEncoder().encode_one(base._frame())
    np.testing.assert_allclose(obs2, np.concatenate([z2, z1, a2]), rtol=1e-6)
    assert obs2.dtype == np.float32 and env.observation_space.contains(obs2)
    # the returned obs is a copy: later steps must not change it
    before = obs1.copy()
    env.step(a1)
    np.testing.assert_array_equal(obs1, before)


def test_lidar_history_normalised_and_ordered():
    base = StandInCameraEnv(lidar=True)
    env = LidarHistoryWrapper(ImitationRewardWrapper(base, RecordingReward()))
    assert env.observation_space.shape == (8 * 2 + 2,)
    obs0, _ = env.reset(seed=1)
    scan0 = base._obs()["lidar"] / 5.0
    np.testing.assert_allclose(obs0[:8], scan0, rtol=1e-6)
    np.testing.assert_allclose(obs0[8:16], scan0, rtol=1e-6)
    a = np.array([0.1, 0.2], np.float32)
    obs1, r, *_ = env.step(a)
    np.testing.assert_allclose(obs1[8:16], scan0, rtol=1e-6)
    np.testing.assert_allclose(obs1[:8], base._obs()["lidar"] / 5.0, rtol=1e-6)
    np.testing.assert_allclose(obs1[16:], a)
    assert 0.0 <= obs1[:16].min() and obs1[:16].max() <= 1.0
    assert r > 0  # the camera reward still runs under the lidar policy input


def test_lidar_wrapper_needs_lidar():
    with pytest.raises(TypeError, match="lidar=True"):
        LidarHistoryWrapper(StandInCameraEnv())


def test_world_switch_is_seeded_and_labelled():
    def make(seed):
        env = WorldSwitchEnv([StandInCameraEnv(), StandInCameraEnv()], ["a", "b"])
        worlds = []
        _, info = env.reset(seed=seed)
        worlds.append(info["world_id"])
        for _ in range(11):
            _, info = env.reset()
            worlds.append(info["world_id"])
        return worlds

    assert make(0) == make(0)
    assert set(make(0)) == {"a", "b"}


def test_world_switch_rejects_mismatched_spaces():
    with pytest.raises(ValueError, match="different spaces"):
        WorldSwitchEnv([StandInCameraEnv(resolution=32), StandInCameraEnv(resolution=16)], ["a", "b"])


def test_env_checker_accepts_wrapped_stack():
    from stable_baselines3.common.env_checker import check_env

    env = LatentHistoryWrapper(ImitationRewardWrapper(StandInCameraEnv(), RecordingReward()), FakeEncoder())
    check_env(env, warn=False)
    from gymnasium.utils.env_checker import check_env as gym_check_env

    gym_check_env(env, skip_render_check=True)


def test_history_controls_slot_holds_the_controls_the_action_left():
    import gymnasium

    import envs  # noqa: F401  (registers the gymnasium ids)

    env = LatentHistoryWrapper(gymnasium.make("voila/Road-01-v0", resolution=32), FakeEncoder(),
                               action_slot="controls")
    assert env.observation_space.shape == (2 * 3 + 2,)
    obs0, _ = env.reset(seed=0)
    controls = env.unwrapped.controls.copy()
    assert controls[0] == 0.0 and controls[1] > 0.0  # a spawn: wheel straight, cruise throttle
    np.testing.assert_allclose(obs0[6:], controls, rtol=1e-6)
    step = np.asarray(env.unwrapped.control_step)
    for action in ([1.0, -1.0], [0.5, 1.0], [1.0, 1.0], [1.0, 0.0]):
        obs, *_ = env.step(np.array(action, np.float32))
        # controls integrate the actions (clipped to [-1, 1]); the slot is that state, not the last action
        controls = np.clip(controls + np.array(action) * step, -1, 1)
        np.testing.assert_allclose(obs[6:], controls, rtol=1e-6)
        assert env.observation_space.contains(obs)
    assert obs[6] == pytest.approx(0.875)  # 0.25 * (1 + 0.5 + 1 + 1); the last action was 1.0


def test_history_without_action_slot():
    base = StandInCameraEnv()
    env = LatentHistoryWrapper(base, FakeEncoder(), action_slot="none")
    assert env.observation_space.shape == (2 * 3,)
    obs0, _ = env.reset(seed=3)
    z0 = FakeEncoder().encode_one(base._frame())
    obs1, *_ = env.step(np.array([0.3, -0.2], np.float32))
    np.testing.assert_allclose(obs1, np.concatenate([FakeEncoder().encode_one(base._frame()), z0]), rtol=1e-6)


def test_history_slot_errors_name_the_fix():
    with pytest.raises(ValueError, match="choose one of"):
        LatentHistoryWrapper(StandInCameraEnv(), FakeEncoder(), action_slot="steering")
    with pytest.raises(TypeError, match="action_slot='action'"):  # a stand-in env has no controls
        LatentHistoryWrapper(StandInCameraEnv(), FakeEncoder(), action_slot="controls")


def test_policy_envs_give_training_and_evaluation_the_same_slot():
    from algorithms.common.policy import PolicyEnvs

    envs = PolicyEnvs(encoder=FakeEncoder(), action_slot="controls")
    for env in (envs.make("voila/Road-01-v0"), envs.make("voila/Road-01-v0", reward_fn=RecordingReward())):
        obs, _ = env.reset(seed=1)
        obs, *_ = env.step(np.array([1.0, 0.0], np.float32))
        np.testing.assert_allclose(obs[6:], env.unwrapped.controls, rtol=1e-6)
        assert obs[6] == pytest.approx(0.25)
