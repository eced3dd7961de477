"""train_gaifo on the real road world (tiny budgets): demos encoded, worlds assigned, policy evaluable."""

import csv
import json

import numpy as np
import pytest
import torch

from algorithms.common.evaluation import evaluate_policy_on_world
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.train import train_gaifo
from core.config import ConfigError

torch.set_num_threads(1)
WORLDS = ["voila/Road-01-v0", "voila/Road-02-v0"]


@pytest.fixture(scope="module")
def demos():
    from envs.demos import cached_demo

    return [cached_demo(w, "car", resolution=64, seed=0, lossless=True) for w in WORLDS]  # as the harness gives GAIfO


def _config(**changes):
    base = dict(total_steps=96, n_envs=2, n_steps=24, batch_size=24, n_epochs=1, net_arch=(32, 32),
                disc_net_arch=(32,), disc_batch_size=16, disc_updates_per_round=2, checkpoint_every_steps=48,
                max_episode_steps=20)
    base.update(changes)
    return GaifoConfig(**base)


@pytest.mark.parametrize("n_envs", [2, 1])  # 2 envs: one per world; 1 env: world switching per episode
def test_train_on_road_then_evaluate(tiny_road_encoder, demos, tmp_path, n_envs):
    out = tmp_path / "run"
    trained = train_gaifo(_config(n_envs=n_envs, batch_size=24 if n_envs == 2 else 12), WORLDS, demos, tiny_road_encoder,
                          out, seed=0, progress=False)
    meta = trained.meta
    assert meta["total_steps"] == 96 and meta["latent_dim"] == 8
    from envs.demos import load_demo

    n_frames = sum(len(load_demo(p).frames) for p in demos)
    assert meta["expert_transitions"] == n_frames - len(demos)  # pairs never cross two videos
    assert json.loads((out / "meta.json").read_text())["best_by"] == "deterministic_return"
    assert GaifoConfig.from_dict(json.loads((out / "config.json").read_text())).n_envs == n_envs
    with open(out / "logs" / "episodes.csv") as f:
        episode_rows = list(csv.DictReader(f))
    assert len(episode_rows) >= 96 // 20  # 20-step episodes finished and were logged
    # D rewrites the rewards after the rollout: the step-time reward is the env's, so it is not logged as
    # the learner's return; the env's progress is
    assert all(r["return"] == "" and r["env_return"] != "" for r in episode_rows)
    trajs = evaluate_policy_on_world(trained.policy_fn, "voila/Road-03-v0", "car", n_episodes=1, seed=0,
                                     make_env=trained.make_eval_env, max_steps=5)
    assert trajs[0].xy.shape == (trajs[0].length_steps + 1, 2) and np.isfinite(trajs[0].xy).all()


def test_bad_arguments_fail_clearly(tiny_road_encoder, demos, tmp_path):
    with pytest.raises(ValueError, match="train_worlds is empty"):
        train_gaifo(_config(), [], demos, tiny_road_encoder, tmp_path, seed=0, progress=False)
    with pytest.raises(ValueError, match="record-demo"):
        train_gaifo(_config(), WORLDS, [], tiny_road_encoder, tmp_path, seed=0, progress=False)
    with pytest.raises(ConfigError, match="max_episode_steps"):
        _config(max_episode_steps=0)
