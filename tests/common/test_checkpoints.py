"""Checkpoints + resume, episode-terms CSV, appending progress CSV (tiny SAC on the stand-in env)."""

import csv

import numpy as np
import torch
from stable_baselines3 import SAC

from algorithms.common.checkpoints import (
    EpisodeTermsCallback,
    ResumableCheckpointCallback,
    TqdmCallback,
    configure_logger,
    latest_checkpoint,
    load_checkpoint,
)
from algorithms.common.wrappers import ImitationRewardWrapper, LatentHistoryWrapper

from .conftest import RecordingReward, StandInCameraEnv
from .test_wrappers import FakeEncoder


def make_env():
    return LatentHistoryWrapper(ImitationRewardWrapper(StandInCameraEnv(max_steps=12), RecordingReward()),
                                FakeEncoder())


def tiny_sac(env, seed=0):
    return SAC("MlpPolicy", env, learning_starts=10, batch_size=8, buffer_size=500, seed=seed, device="cpu",
               policy_kwargs={"net_arch": [16, 16]})


def test_checkpoint_resume_continues_step_count(tmp_path):
    ckpt_dir = tmp_path / "ckpt"
    counter = {"n": 0}

    def extra():
        counter["n"] += 1
        counter["np_state"] = np.random.get_state()[1].copy()
        return {"disc": torch.arange(3), "saves": counter["n"]}

    model = tiny_sac(make_env())
    model.set_logger(configure_logger(tmp_path / "log"))
    cb = ResumableCheckpointCallback(ckpt_dir, every_steps=25, extra_state=extra, keep_last=2)
    model.learn(60, callback=[cb, EpisodeTermsCallback(tmp_path / "log" / "episodes.csv"), TqdmCallback(60, disable=True)])
    latest = latest_checkpoint(ckpt_dir)
    assert latest is not None and latest.steps == 50
    assert latest.replay_buffer_path is not None and latest.extra_path is not None
    assert sorted(p.name for p in ckpt_dir.glob("*.zip")) == ["model_25_steps.zip", "model_50_steps.zip"]
    np_state_after_save = counter["np_state"]

    np.random.seed(12345)  # scramble: resume must restore the saved RNG state
    resumed, extra_state = load_checkpoint(latest, SAC, make_env(), device="cpu")
    assert extra_state["saves"] == 2 and torch.equal(extra_state["disc"], torch.arange(3))
    assert resumed.num_timesteps == 50
    assert resumed.replay_buffer.size() == 50
    np.testing.assert_array_equal(np.random.get_state()[1], np_state_after_save)

    resumed.set_logger(configure_logger(tmp_path / "log"))
    cb2 = ResumableCheckpointCallback(ckpt_dir, every_steps=25, keep_last=2)
    resumed.learn(90 - resumed.num_timesteps, reset_num_timesteps=False,
                  callback=[cb2, EpisodeTermsCallback(tmp_path / "log" / "episodes.csv")])
    assert resumed.num_timesteps == 90
    assert latest_checkpoint(ckpt_dir).steps == 75  # the schedule continued: 75, not 50 + 25 * k from zero
    assert not (ckpt_dir / "model_25_steps.zip").exists()  # pruned to keep_last

    with open(tmp_path / "log" / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 5  # 12-step episodes over 90 steps, across the resume
    assert {"return", "length", "green_mean", "steer_last"} <= set(rows[0])
    steps = [int(r["step"]) for r in rows]
    assert steps == sorted(steps) and steps[-1] > 50
    for r in rows:
        assert 1 <= int(r["length"]) <= 12
        assert 0.0 <= float(r["green_mean"]) <= 1.0


def test_latest_checkpoint_ignores_incomplete_and_missing(tmp_path):
    assert latest_checkpoint(tmp_path / "nope") is None
    (tmp_path / "model_10_steps.extra.pt").write_bytes(b"x")  # no zip: an interrupted save
    (tmp_path / "model_20_steps.tmp.zip").write_bytes(b"x")
    assert latest_checkpoint(tmp_path) is None


def test_progress_csv_appends_on_resume(tmp_path):
    log = configure_logger(tmp_path, tensorboard=False)
    log.record("a", 1)
    log.dump(1)
    log.close()
    log = configure_logger(tmp_path, tensorboard=False)
    log.record("a", 2)
    log.record("b", 3)
    log.dump(2)
    log.close()
    with open(tmp_path / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["a"] for r in rows] == ["1", "2"]
    assert rows[1]["b"] == "3" and rows[0]["b"] == ""
