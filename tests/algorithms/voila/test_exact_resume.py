"""VOILA (SAC) on two real road worlds: a run stopped right after its first checkpoint and resumed ends
byte-identical to the uninterrupted run (weights, training episodes, evaluation trajectory)."""

import io
import shutil

import numpy as np
import pandas as pd
import pytest
import torch
from stable_baselines3.common.save_util import load_from_zip_file

from algorithms.common.evaluation import evaluate_policy_on_world
from algorithms.voila.config import VoilaConfig
from algorithms.voila.train import train_voila

torch.set_num_threads(1)
WORLDS = ["voila/Road-01-v0", "voila/Road-02-v0"]


@pytest.fixture(scope="module")
def demos():
    from envs.demos import cached_demo

    return [cached_demo(w, "car", resolution=64, seed=0) for w in WORLDS]


def _config():
    config = VoilaConfig(total_steps=36, learning_starts=8, batch_size=8, buffer_size=200, net_arch=(16, 16),
                         checkpoint_every_steps=12, max_episode_steps=8, device="cpu")
    config.override("reward.resolution_px", 64)
    return config


def _episodes(run_dir):
    return (run_dir / "logs" / "episodes.csv").read_text().splitlines()


@pytest.mark.long  # two SAC trainings
def test_resume_after_first_checkpoint_is_byte_identical(tiny_road_encoder, demos, tmp_path):
    full = train_voila(_config(), WORLDS, demos, tiny_road_encoder, tmp_path / "full", seed=0, progress=False)
    ckpts = sorted((tmp_path / "full" / "checkpoints").glob("*_steps.zip"), key=lambda p: int(p.name.split("_")[1]))
    first = ckpts[0]
    first_step = int(first.name.split("_")[1])
    assert 12 <= first_step < 36

    # what a kill after the first checkpoint (and just before the end) leaves: that checkpoint's files and
    # the logs of every step; the rows logged after the checkpoint are dropped and logged again
    stopped = tmp_path / "stopped"
    (stopped / "checkpoints").mkdir(parents=True)
    for path in first.parent.glob(first.name[: -len(".zip")] + ".*"):
        shutil.copy(path, stopped / "checkpoints" / path.name)
    shutil.copy(tmp_path / "full" / "written.json", stopped / "written.json")  # the run's record of its files
    (stopped / "logs").mkdir()
    for name in ("episodes.csv", "progress.csv"):
        shutil.copy(tmp_path / "full" / "logs" / name, stopped / "logs" / name)
    resumed = train_voila(_config(), WORLDS, demos, tiny_road_encoder, stopped, seed=0, progress=False)
    assert resumed.meta["resumed_from_step"] == first_step and resumed.meta["total_steps"] == 36

    # the training episodes: same steps, worlds, returns, F/V terms, to the last digit, none doubled
    after = [row for row in _episodes(tmp_path / "full")[1:] if int(row.split(",")[0]) > first_step]
    assert len(after) >= 2 and _episodes(stopped) == _episodes(tmp_path / "full")
    progress = [(d / "logs" / "progress.csv").read_text() for d in (tmp_path / "full", stopped)]
    if progress[0]:  # SB3 dumps every 10 episodes: a run this short may have logged nothing
        steps = [pd.read_csv(io.StringIO(t))["time/total_timesteps"].tolist() for t in progress]
        assert steps[0] == steps[1]
    else:
        assert progress[1] == ""
    assert len({row.split(",")[2] for row in _episodes(tmp_path / "full")[1:]}) == 2  # both worlds were driven

    _, a, _ = load_from_zip_file(tmp_path / "full" / "final" / "model.zip", load_data=False)
    _, b, _ = load_from_zip_file(stopped / "final" / "model.zip", load_data=False)
    for key, value in a["policy"].items():
        assert torch.equal(value, b["policy"][key]), key
    for key, value in a["critic.optimizer"]["state"].items():
        assert torch.equal(value["exp_avg_sq"], b["critic.optimizer"]["state"][key]["exp_avg_sq"])

    # a finished run reloads its final model (tensors only) and trains nothing
    again = train_voila(_config(), WORLDS, demos, tiny_road_encoder, stopped, seed=0, progress=False)
    assert again.meta["resumed_from_step"] == 36 and again.meta["total_steps"] == 36

    runs = [evaluate_policy_on_world(t.policy_fn, WORLDS[1], "car", n_episodes=1, seed=3, make_env=t.make_eval_env,
                                     max_steps=20) for t in (full, resumed, again)]
    np.testing.assert_array_equal(runs[0][0].xy, runs[1][0].xy)
    np.testing.assert_array_equal(runs[0][0].xy, runs[2][0].xy)
