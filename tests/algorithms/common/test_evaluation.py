"""The evaluation loop: trajectory shapes, seeding, episode caps, the on_reset hook."""

import gymnasium
import numpy as np
import pytest

from algorithms.common.evaluation import Trajectory, evaluate_on_seeds, evaluate_policy_on_world
from algorithms.common.policy import PolicyEnvs
from tests.algorithms.common.conftest import STANDIN_ID


def straight(obs):
    return np.zeros(2, np.float32)


def test_trajectories_have_the_right_shape():
    trajs = evaluate_policy_on_world(straight, STANDIN_ID, "car", n_episodes=3, seed=5)
    assert len(trajs) == 3 and all(isinstance(t, Trajectory) for t in trajs)
    for k, t in enumerate(trajs):
        assert t.episode == k and t.world_id == STANDIN_ID
        assert t.xy.dtype == np.float64 and t.xy.shape == (t.length_steps + 1, 2)
        assert np.all(np.diff(t.xy[:, 0]) > 0)  # driving forward
    # randomised spawns: different episodes start at different places; same seed, same spawns
    assert trajs[0].xy[0, 1] != trajs[1].xy[0, 1]
    again = evaluate_policy_on_world(straight, STANDIN_ID, "car", n_episodes=3, seed=5)
    np.testing.assert_array_equal(trajs[2].xy, again[2].xy)


def test_collisions_and_caps():
    def hard_left(obs):
        return np.array([1.0, 1.0], np.float32)

    trajs = evaluate_policy_on_world(hard_left, STANDIN_ID, "car", n_episodes=2, seed=0)
    assert all(t.collided for t in trajs)
    capped = evaluate_policy_on_world(straight, STANDIN_ID, "car", n_episodes=1, seed=0, max_steps=7)
    assert capped[0].length_steps == 7 and capped[0].truncated and not capped[0].collided


def test_make_env_and_on_reset_hook():
    seen = []

    class Policy:
        def __call__(self, obs):
            assert obs.shape == (16, 16, 3)
            return np.zeros(2, np.float32)

        def on_reset(self, env):
            seen.append(type(env).__name__)

    trajs = evaluate_policy_on_world(Policy(), "ignored", None, n_episodes=2, seed=0,
                                     make_env=lambda w: gymnasium.make(STANDIN_ID, resolution=16), max_steps=3)
    assert seen == ["StandInCameraEnv", "StandInCameraEnv"]
    assert [t.world_id for t in trajs] == ["ignored", "ignored"]


def test_bad_episode_count():
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate_policy_on_world(straight, STANDIN_ID, "car", n_episodes=0, seed=0)


def test_one_env_per_world_gives_the_episodes_of_a_fresh_env_per_episode(tiny_road_encoder):
    """The eval env is built once per world and reset per seed: each episode must be the one a fresh env
    gives, whatever ran before it on that env (latent history and controls slot included)."""
    weights = np.random.default_rng(0).normal(0, 1, (2, 2 * tiny_road_encoder.latent_dim + 2))

    def policy(obs):  # reads the whole history observation, so a stale slot would change the path
        return np.tanh(weights @ np.asarray(obs, np.float64)).astype(np.float32)

    envs = PolicyEnvs(encoder=tiny_road_encoder, action_slot="controls", max_episode_steps=25)
    world, seeds = "voila/Road-01-v0", [7, 3, 7]
    env = envs.make(world)
    try:
        reused = evaluate_on_seeds(policy, env, world, seeds)
    finally:
        env.close()
    fresh = [evaluate_policy_on_world(policy, world, None, 1, seed, make_env=envs.make)[0] for seed in seeds]
    assert [t.episode for t in reused] == [0, 1, 2]
    for a, b in zip(reused, fresh, strict=True):
        np.testing.assert_array_equal(a.xy, b.xy)
        assert (a.collided, a.length_steps, a.return_) == (b.collided, b.length_steps, b.return_)
    assert not np.array_equal(reused[0].xy, reused[1].xy)  # the seeds' spawns differ


def test_before_episode_gets_each_seed_before_its_reset():
    seen = []
    env = gymnasium.make(STANDIN_ID)
    try:
        evaluate_on_seeds(straight, env, STANDIN_ID, [4, 9], max_steps=2, before_episode=seen.append)
    finally:
        env.close()
    assert seen == [4, 9]


def _stopping_policy(brake):
    """Steer the wheel back to centre and brake (road: throttle -1; hallway: speed control to 0), reading the
    controls c_t from the history observation's last slot: a pure function of the observation."""

    def policy(obs):
        steer, throttle = np.asarray(obs, np.float64)[-2:]
        return np.clip([-steer / 0.25, brake(throttle)], -1, 1).astype(np.float32)

    return policy


@pytest.mark.parametrize("world, brake", [("voila/Road-03-v0", lambda c: -1.0),
                                          ("voila/Hallway-v0", lambda c: -c / 0.15)])
def test_parked_episodes_fast_forward_to_the_same_trajectories(tiny_road_encoder, world, brake):
    """A policy that stops reaches a fixed point; evaluation then copies the last step to the time limit
    instead of simulating it, and every trajectory is the one full simulation gives."""
    envs = PolicyEnvs(encoder=tiny_road_encoder, action_slot="controls", max_episode_steps=60)
    policy, seeds = _stopping_policy(brake), [0, 1, 2]
    runs = {}
    for stop_at_rest in (False, True):
        env = envs.make(world)
        try:
            runs[stop_at_rest] = evaluate_on_seeds(policy, env, world, seeds, stop_at_rest=stop_at_rest)
        finally:
            env.close()
    for full, fast in zip(runs[False], runs[True], strict=True):
        np.testing.assert_array_equal(full.xy, fast.xy)
        assert (full.length_steps, full.return_, full.collided, full.truncated) == \
               (fast.length_steps, fast.return_, fast.collided, fast.truncated)
        assert full.fast_forwarded_steps == 0
    parked = [t for t in runs[True] if t.fast_forwarded_steps]
    assert parked, "no episode reached a fixed point: the test's policy no longer stops the vehicle"
    assert all(t.length_steps == 60 and t.truncated for t in parked)


def test_a_moving_policy_and_a_hand_held_camera_are_never_cut(tiny_road_encoder):
    envs = PolicyEnvs(encoder=tiny_road_encoder, action_slot="controls", max_episode_steps=20)
    env = envs.make("voila/Road-03-v0")
    try:
        (moving,) = evaluate_on_seeds(straight, env, "voila/Road-03-v0", [0], stop_at_rest=True)
    finally:
        env.close()
    assert moving.fast_forwarded_steps == 0
    human = gymnasium.make("voila/Hallway-v0", rig="human", resolution=16)
    try:
        human.reset(seed=0)
        assert human.unwrapped.rest_state() is None  # the phone sways and bobs: frames change while standing
    finally:
        human.close()
