"""VOILA trainer on the real road world: determinism, checkpoint/resume, lidar variant, config checks."""

import json

import numpy as np
import pytest
import torch

from algorithms.common.evaluation import evaluate_policy_on_world
from algorithms.common.rae import RAEConfig, collect_frames, load_or_train_rae
from algorithms.common.trainer import META_KEYS
from algorithms.voila.config import VoilaConfig
from algorithms.voila.train import main, make_training_env, train_voila
from core.config import ConfigError

torch.set_num_threads(1)
WORLD = "voila/Road-01-v0"


@pytest.fixture(scope="module")
def encoder():
    config = RAEConfig.cpu(resolution_px=32, latent_dim=8, n_frames=32, train_steps=5, batch_size=16, device="cpu")
    frames = collect_frames([WORLD], "car", 32, 32, seed=0, rollout_max_steps=16)
    assert frames.shape == (32, 32, 32, 3) and frames.std() > 0  # real rendered frames, not blank
    return load_or_train_rae([WORLD], "car", config, seed=0, frames=frames, progress=False)


@pytest.fixture(scope="module")
def demo():
    from envs.demos import cached_demo

    return cached_demo(WORLD, "car", resolution=64, seed=0)


def tiny_config(**changes):
    config = VoilaConfig(total_steps=40, learning_starts=15, batch_size=16, buffer_size=1000, net_arch=(32, 32),
                         checkpoint_every_steps=20, max_episode_steps=25, device="cpu")
    config.override("reward.resolution_px", 64)
    for key, value in changes.items():
        config.override(key, value)
    return config


def rollout_rewards(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    rewards, observations, terms = [], [obs], []
    for a in actions:
        obs, r, terminated, truncated, info = env.step(a)
        rewards.append(r)
        observations.append(obs)
        terms.append(info["reward_terms"])
        if terminated or truncated:
            break
    return np.array(rewards), np.stack(observations), terms


def test_same_seed_same_rewards(encoder, demo):
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, size=(12, 2)).astype(np.float32)
    config = tiny_config()
    runs = []
    for _ in range(2):
        env = make_training_env(config, [WORLD], [demo], encoder, "car")
        runs.append(rollout_rewards(env, 7, actions))
        env.close()
    (r1, o1, t1), (r2, o2, t2) = runs
    assert len(r1) >= 3
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(o1, o2)
    assert t1 == t2
    assert {"F", "V", "matches", "retrieval_index"} <= set(t1[0])
    assert o1.shape[1] == 2 * encoder.latent_dim + 2
    # a matched demo from the same road: the imitator near the start finds the demo (F > 0)
    assert t1[0]["F"] > 0 and t1[0]["matches"] >= 10


def test_train_checkpoint_resume_and_evaluate(encoder, demo, tmp_path):
    out = tmp_path / "run"
    trained = train_voila(tiny_config(), [WORLD], [demo], encoder, out, seed=0, progress=False)
    assert trained.meta["total_steps"] == 40 and trained.meta["resumed_from_step"] == 0
    assert set(META_KEYS) <= set(trained.meta) and trained.meta["selected"] == "final"
    for name in ("final/model.zip", "config.json", "meta.json", "selection.json", "logs/episodes.csv",
                 "logs/progress.csv"):
        assert (out / name).exists(), name
    # checkpoints wait for the first episode end at or after each multiple of 20 steps (exact resume)
    ends = [int(line.split(",")[0]) for line in (out / "logs/episodes.csv").read_text().splitlines()[1:]]
    saved = sorted(int(p.name.split("_")[1]) for p in (out / "checkpoints").glob("*.zip"))
    assert saved and saved[0] >= 20 and set(saved) <= set(ends)
    assert VoilaConfig.from_dict(json.loads((out / "config.json").read_text())).total_steps == 40

    # an interrupted run: drop the final model, resume from the last checkpoint with a larger budget
    (out / "final" / "model.zip").unlink()
    resumed = train_voila(tiny_config(total_steps=60), [WORLD], [demo], encoder, out, seed=0, progress=False)
    assert resumed.meta["resumed_from_step"] == saved[-1] and resumed.meta["total_steps"] == 60

    eval_env = resumed.make_eval_env("voila/Road-03-v0")  # evaluated with the episode cap it trained with
    assert eval_env.get_wrapper_attr("_max_episode_steps") == 25 and "reward_terms" not in eval_env.reset(seed=0)[1]
    eval_env.close()
    trajs = evaluate_policy_on_world(resumed.policy_fn, "voila/Road-03-v0", "car", n_episodes=1, seed=0,
                                     make_env=resumed.make_eval_env, max_steps=5)
    assert trajs[0].xy.shape == (trajs[0].length_steps + 1, 2)


def test_lidar_variant_trains(tmp_path):
    from envs.demos import cached_demo

    hallway = "voila/Hallway-v0"  # lidar exists on hallway worlds
    hall_demo = cached_demo(hallway, "robot", resolution=64, seed=0)
    trained = train_voila(tiny_config(policy_input="lidar", total_steps=20, learning_starts=10, max_episode_steps=10),
                          [hallway], [hall_demo], None, tmp_path / "lidar", seed=0, progress=False)
    assert trained.meta["algorithm"] == "voila-lidar" and trained.meta["rig"] == "robot"
    env = trained.make_eval_env(hallway)
    obs, _ = env.reset(seed=0)
    n_beams = env.unwrapped.observation_space["lidar"].shape[0]
    assert obs.shape == (2 * n_beams + 2,) and 0.0 <= obs[: 2 * n_beams].min() <= obs[: 2 * n_beams].max() <= 1.0
    assert trained.policy_fn(obs).shape == (2,)
    env.close()


def test_config_checks(demo, tmp_path):
    with pytest.raises(ConfigError, match="unknown config key 'total_step'"):
        VoilaConfig().override("total_step", "10")
    with pytest.raises(ConfigError, match="policy_input"):
        VoilaConfig(policy_input="pixels")
    config = tiny_config(gamma=0.9)
    with pytest.raises(ConfigError, match="reward.gamma"):
        train_voila(config, [WORLD], [demo], None, tmp_path, seed=0)
    with pytest.raises(ValueError, match="one demonstration per training world"):
        train_voila(tiny_config(), [WORLD, "voila/Road-02-v0"], [demo], None, tmp_path, seed=0)
    assert main(["--out", str(tmp_path / "cli"), "--set", "gamma=0.5"]) == 2
