"""Checkpoints + exact resume, episode-terms CSV, appending progress CSV (tiny SAC on the stand-in env)."""

import csv
import shutil

import numpy as np
import pytest
import torch
from stable_baselines3 import SAC

from algorithms.common.checkpoints import (
    EpisodeStartRecorder,
    EpisodeTermsCallback,
    ResumableCheckpointCallback,
    TqdmCallback,
    configure_logger,
    drop_log_rows_after,
    latest_checkpoint,
    load_checkpoint,
    read_plain,
)
from algorithms.common.wrappers import ImitationRewardWrapper, LatentHistoryWrapper
from tests.algorithms.common.conftest import RecordingReward, StandInCameraEnv
from tests.algorithms.common.test_wrappers import FakeEncoder


def make_env():
    return EpisodeStartRecorder(LatentHistoryWrapper(
        ImitationRewardWrapper(StandInCameraEnv(max_steps=12), RecordingReward()), FakeEncoder()))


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
    ends = [int(r["step"]) for r in csv.DictReader(open(tmp_path / "log" / "episodes.csv"))]
    # saved at the first episode end at or after each multiple of 25 (none after the last step)
    expected = sorted({min(e for e in ends if e >= k) for k in (25, 50) if any(k <= e < 60 for e in ends)})
    latest = latest_checkpoint(ckpt_dir)
    assert latest is not None and latest.steps == expected[-1]
    assert latest.replay_buffer_path is not None and latest.extra_path is not None
    assert sorted(p.name for p in ckpt_dir.glob("*.zip")) == sorted(f"model_{s}_steps.zip" for s in expected)
    np_state_after_save = counter["np_state"]

    with pytest.raises(TypeError, match="not its class"):  # the pre-format-2 call: load into a class
        load_checkpoint(latest, SAC)
    np.random.seed(12345)  # scramble: resume must restore the saved RNG state
    resumed = tiny_sac(make_env())
    extra_state = load_checkpoint(latest, resumed)
    assert extra_state["saves"] == len(expected) and torch.equal(extra_state["disc"], torch.arange(3))
    assert resumed.num_timesteps == latest.steps
    assert resumed.replay_buffer.size() == latest.steps
    np.testing.assert_array_equal(np.random.get_state()[1], np_state_after_save)

    resumed.set_logger(configure_logger(tmp_path / "log"))
    cb2 = ResumableCheckpointCallback(ckpt_dir, every_steps=25, keep_last=2)
    resumed.learn(120 - resumed.num_timesteps, reset_num_timesteps=False,
                  callback=[cb2, EpisodeTermsCallback(tmp_path / "log" / "episodes.csv")])
    assert resumed.num_timesteps == 120
    assert latest_checkpoint(ckpt_dir).steps >= 75  # the schedule continued from the resumed step
    assert len(list(ckpt_dir.glob("*.zip"))) == 2  # pruned to keep_last

    with open(tmp_path / "log" / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 5  # episodes of at most 12 steps over 120 steps, across the resume
    assert {"return", "length", "green_mean", "steer_last"} <= set(rows[0])
    for r in rows:
        assert 1 <= int(r["length"]) <= 12
        assert 0.0 <= float(r["green_mean"]) <= 1.0


def assert_same(x, y):
    """Nested state dicts equal exactly (tensors bit for bit)."""
    if isinstance(x, torch.Tensor):
        assert torch.equal(x, y)
    elif isinstance(x, dict):
        assert x.keys() == y.keys()
        for k in x:
            assert_same(x[k], y[k])
    elif isinstance(x, (list, tuple)):
        assert len(x) == len(y)
        for u, v in zip(x, y, strict=True):
            assert_same(u, v)
    else:
        assert x == y


def _run(tmp_path, name, steps, checkpoint=None):
    """SAC for ``steps`` (resumed from ``checkpoint`` when given); its weights, buffer and episode log."""
    model = tiny_sac(make_env())
    if checkpoint is not None:
        load_checkpoint(checkpoint, model)
    log = tmp_path / name
    model.set_logger(configure_logger(log, tensorboard=False))
    callbacks = [ResumableCheckpointCallback(tmp_path / name / "ckpt", every_steps=20, keep_last=10),
                 EpisodeTermsCallback(log / "episodes.csv")]
    model.learn(steps - model.num_timesteps, callback=callbacks, reset_num_timesteps=checkpoint is None)
    with open(log / "episodes.csv") as f:
        episodes = [(r["step"], r["return"], r["length"]) for r in csv.DictReader(f)]
    return model, episodes


def test_resume_from_a_checkpoint_is_exact(tmp_path):
    """A run stopped right after its first checkpoint and resumed takes exactly the uninterrupted run's
    steps: same episodes, replay buffer, weights, optimiser moments and entropy coefficient."""
    full, full_episodes = _run(tmp_path, "full", 80)
    # the folder as a kill right after the first checkpoint leaves it: only that checkpoint's files
    stopped = tmp_path / "stopped"
    first = sorted((tmp_path / "full" / "ckpt").glob("*_steps.zip"), key=lambda p: int(p.name.split("_")[1]))[0]
    stopped.mkdir()
    for path in first.parent.glob(first.name[: -len(".zip")] + ".*"):
        shutil.copy(path, stopped / path.name)
    ckpt = latest_checkpoint(stopped)
    assert 20 <= ckpt.steps < 80
    resumed, resumed_episodes = _run(tmp_path, "resumed", 80, checkpoint=ckpt)
    assert resumed_episodes == [e for e in full_episodes if int(e[0]) > ckpt.steps]
    assert full.replay_buffer.pos == resumed.replay_buffer.pos == 80
    for name in ("observations", "actions", "rewards", "dones"):
        np.testing.assert_array_equal(getattr(full.replay_buffer, name), getattr(resumed.replay_buffer, name))
    a, b = full.get_parameters(), resumed.get_parameters()
    assert a.keys() == b.keys()
    for key in a["policy"]:
        assert torch.equal(a["policy"][key], b["policy"][key]), key
    for opt in ("actor.optimizer", "critic.optimizer", "ent_coef_optimizer"):
        assert_same(a[opt], b[opt])
    assert torch.equal(full.log_ent_coef, resumed.log_ent_coef)
    assert full._n_updates == resumed._n_updates and full._episode_num == resumed._episode_num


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


def _ppo_run(tmp_path, name, steps, checkpoint=None):
    """PPO on two stand-in envs, each ``EpisodeStartRecorder(Monitor(env))``; resumed from ``checkpoint``."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def one():
        return EpisodeStartRecorder(Monitor(LatentHistoryWrapper(
            ImitationRewardWrapper(StandInCameraEnv(max_steps=12), RecordingReward()), FakeEncoder())))

    model = PPO("MlpPolicy", DummyVecEnv([one, one]), n_steps=32, batch_size=32, n_epochs=2, seed=5, device="cpu",
                policy_kwargs={"net_arch": [16]})
    if checkpoint is not None:
        load_checkpoint(checkpoint, model)
    model.set_logger(configure_logger(tmp_path / name, tensorboard=False))
    callbacks = [ResumableCheckpointCallback(tmp_path / name / "ckpt", every_steps=64, keep_last=10),
                 EpisodeTermsCallback(tmp_path / name / "episodes.csv")]
    model.learn(steps - model.num_timesteps, callback=callbacks, reset_num_timesteps=checkpoint is None)
    with open(tmp_path / name / "episodes.csv") as f:
        return model, [(r["step"], r["env"], r["return"], r["length"]) for r in csv.DictReader(f)]


def test_on_policy_resume_mid_episode_is_exact(tmp_path):
    """PPO checkpoints at a rollout start, with its envs mid-episode: the recorder replays each episode in
    progress, so the resumed run equals the uninterrupted one (weights, episodes incl. Monitor's returns)."""
    full, full_episodes = _ppo_run(tmp_path, "full", 256)
    stopped = tmp_path / "stopped"
    stopped.mkdir()
    first = tmp_path / "full" / "ckpt" / "model_64_steps.zip"
    for path in first.parent.glob("model_64_steps.*"):
        shutil.copy(path, stopped / path.name)
    ckpt = latest_checkpoint(stopped)
    starts = read_plain(ckpt.extra_path)["episode_starts"]
    assert any(len(s["actions"]) > 0 for s in starts)  # mid-episode: there is something to replay
    resumed, resumed_episodes = _ppo_run(tmp_path, "resumed", 256, checkpoint=ckpt)
    # episode ends at the same steps in the same envs; their returns from Monitor (rebuilt by the replay;
    # EpisodeTermsCallback's own sums restart at the resume, so its first row per env is partial: logs only)
    assert [e[:2] for e in resumed_episodes] == [e[:2] for e in full_episodes if int(e[0]) > ckpt.steps]
    assert [(e["r"], e["l"]) for e in full.ep_info_buffer] == [(e["r"], e["l"]) for e in resumed.ep_info_buffer]
    assert len(full.ep_info_buffer) > 10
    assert_same(full.get_parameters(), resumed.get_parameters())


def test_drop_log_rows_after_keeps_rows_up_to_the_checkpoint(tmp_path):
    (tmp_path / "progress.csv").write_text("time/total_timesteps,loss\n10,1.0\n20,0.5\n30,\n")
    (tmp_path / "episodes.csv").write_text("step,return\n12,1.5\n20,2.0\n21,3.0\n")
    drop_log_rows_after(tmp_path, 20)
    assert (tmp_path / "progress.csv").read_text().splitlines() == ["time/total_timesteps,loss", "10,1.0", "20,0.5"]
    assert (tmp_path / "episodes.csv").read_text().splitlines() == ["step,return", "12,1.5", "20,2.0"]
    drop_log_rows_after(tmp_path / "missing", 5)  # no logs yet: nothing to do


def test_episode_log_names_env_and_imitation_returns(tmp_path):
    """Every learner logs ``returns/env_return`` (the world's reward, unseen by the learner) and
    ``returns/imitation_return`` (what it optimises). Here they differ: the stand-in's env reward is
    -|y| per step, the imitation reward a frame's green level."""
    import pandas as pd

    model = SAC("MlpPolicy", make_env(), learning_starts=10, batch_size=8, buffer_size=500, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16, 16]})
    model.set_logger(configure_logger(tmp_path / "log", tensorboard=False))
    model.learn(150, callback=[EpisodeTermsCallback(tmp_path / "log" / "episodes.csv")], log_interval=2)
    episodes = pd.read_csv(tmp_path / "log" / "episodes.csv")
    assert (episodes["env_return"] <= 0).all() and (episodes["return"] > 0).all()  # -|y| sums vs green levels
    progress = pd.read_csv(tmp_path / "log" / "progress.csv")
    logged = progress.dropna(subset=["returns/env_return"])
    assert len(logged) >= 2
    assert (logged["returns/env_return"] <= 0).all() and (logged["returns/imitation_return"] > 0).all()


def test_a_quoted_library_message_is_one_line_cut_at_a_sentence():
    from algorithms.common.checkpoints import MESSAGE_CHARS, _first_line

    long = RuntimeError("Weights only load failed. " + "This file can still be loaded, to do so you have two "
                        "options.\n\t(1) In PyTorch 2.6 we changed the default value of the `weights_only` argument "
                        "in `torch.load` from `False` to `True`. Re-running `torch.load` with `weights_only` set to "
                        "`False` will likely succeed, but it can result in arbitrary code execution.")
    text = _first_line(long)
    assert "\n" not in text and "\t" not in text and text.startswith("RuntimeError: Weights only load failed.")
    assert text.endswith(". [...]") and len(text) <= MESSAGE_CHARS + len("RuntimeError: ") + len(" [...]")
    assert _first_line(ValueError("short")) == "ValueError: short"


@pytest.mark.parametrize("learner_return", [True, False])
def test_episode_log_leaves_the_return_empty_when_rewards_are_relabelled(tmp_path, learner_return):
    """A learner whose rewards are rewritten after the step (GAIfO) gets an empty ``return`` column, not the
    env's reward under the learner's name; ``env_return`` and the length are written either way."""
    model = tiny_sac(make_env())
    model.set_logger(configure_logger(tmp_path / "log", tensorboard=False))
    model.learn(40, callback=[EpisodeTermsCallback(tmp_path / "log" / "episodes.csv", learner_return=learner_return)])
    with open(tmp_path / "log" / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows and all(r["env_return"] != "" and int(r["length"]) > 0 for r in rows)
    assert all((r["return"] != "") == learner_return for r in rows)
