"""``render_resolution``: one camera render per step, every frame an area resample of it."""

import gymnasium
import numpy as np
import pytest

import envs  # noqa: F401
from envs.base import area_resample
from envs.scene import camera

WORLD = "voila/Road-01-v0"


def _counting_renders(monkeypatch) -> list[int]:
    """Patch the one pybullet render call; returns the list of resolutions rendered, in order."""
    calls: list[int] = []
    real = camera.render

    def counted(client_id, view, rig, resolution_px, lighting, **kwargs):
        calls.append(int(resolution_px))
        return real(client_id, view, rig, resolution_px, lighting, **kwargs)

    monkeypatch.setattr(camera, "render", counted)
    return calls


@pytest.mark.parametrize("render_resolution, expected", [(None, [32, 64]), (64, [64])])
def test_renders_per_step(monkeypatch, render_resolution, expected):
    env = gymnasium.make(WORLD, rig="car", resolution=32, reward_resolution=64, render_resolution=render_resolution)
    try:
        env.reset(seed=0)
        calls = _counting_renders(monkeypatch)
        env.step(np.zeros(2, np.float32))
        assert calls == expected
    finally:
        env.close()


def test_one_render_frames_are_resamples_of_the_reward_camera():
    env = gymnasium.make(WORLD, rig="car", resolution=32, reward_resolution=64, render_resolution=64)
    try:
        env.reset(seed=0)
        obs, _, _, _, info = env.step(np.array([0.3, 0.5], np.float32))
        native_reward = env.unwrapped.render_pose(info["pose"], 64)
        # the reward camera is the render itself; the policy frame its area resample, not a 32 px render
        np.testing.assert_array_equal(info["reward_frame"], native_reward)
        np.testing.assert_array_equal(obs, area_resample(native_reward, 32))
        # render_pose makes a policy-sized frame the same way (demonstrations and encoder frames follow it)
        np.testing.assert_array_equal(env.unwrapped.render_pose(info["pose"], 32), obs)
        assert not np.array_equal(obs, env.unwrapped._render(info["pose"], 32, None, None))
    finally:
        env.close()


def test_default_renders_each_frame_at_its_own_size():
    env = gymnasium.make(WORLD, rig="car", resolution=32, reward_resolution=64)
    try:
        obs, info = env.reset(seed=0)
        np.testing.assert_array_equal(obs, env.unwrapped.render_pose(info["pose"], 32))
        np.testing.assert_array_equal(info["reward_frame"], env.unwrapped.render_pose(info["pose"], 64))
    finally:
        env.close()


@pytest.mark.parametrize("bad", [16, 48, 2000, 64.0])
def test_render_resolution_below_a_frame_or_not_an_int_is_refused(bad):
    with pytest.raises(ValueError, match="render_resolution"):
        gymnasium.make(WORLD, rig="car", resolution=32, reward_resolution=64, render_resolution=bad)


def test_policy_frames_follow_the_encoder_render_everywhere():
    """RAE frames, the policy env (training and evaluation) and the env's own render_pose make a policy
    frame the same way when the encoder was trained on resampled frames."""
    from algorithms.common.policy import make_policy_env
    from algorithms.common.rae import collect_frames

    frames = collect_frames([WORLD], "car", n_frames=3, resolution_px=32, seed=0, progress=False, render_px=64)
    native = collect_frames([WORLD], "car", n_frames=3, resolution_px=32, seed=0, progress=False)
    ref = gymnasium.make(WORLD, rig="car", resolution=64)
    try:
        _, info = ref.reset(seed=0)
        # the first frame of the first rollout: the area resample of the 64 px render at the spawn
        np.testing.assert_array_equal(frames[0], area_resample(ref.unwrapped.render_pose(info["pose"], 64), 32))
        assert not np.array_equal(frames[0], native[0])
    finally:
        ref.close()

    class Encoder:  # what make_policy_env and its latent wrapper read of a FrozenEncoder
        resolution_px, render_px, latent_dim = 32, 64, 4

        def encode_one(self, frame):
            return np.zeros(4, np.float32)

    env = make_policy_env(WORLD, "car", encoder=Encoder())
    try:
        assert env.unwrapped.render_resolution == 64 and env.unwrapped.resolution == 32
    finally:
        env.close()
