"""The evaluation loop: trajectory shapes, seeding, episode caps, the on_reset hook."""

import gymnasium
import numpy as np
import pytest

from algorithms.common.evaluation import Trajectory, evaluate_policy_on_world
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
