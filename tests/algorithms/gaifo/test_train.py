"""GAIfO loop on the stand-in latent world: relabelling reaches PPO's update; checkpoints resume."""

import json
import shutil

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

from algorithms.common.trainer import META_KEYS
from algorithms.gaifo import relabel
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.train import expert_transitions, latest_checkpoint, train_gaifo_on_envs
from algorithms.gaifo.transitions import absorbing_value, fixed_length_value
from tests.algorithms.gaifo.gaifo_standin import LATENT, LatentLineEnv, expert_latents


def _config(**changes) -> GaifoConfig:
    base = dict(total_steps=256, n_envs=2, n_steps=64, batch_size=64, n_epochs=2, net_arch=(32, 32),
                disc_net_arch=(32,), disc_batch_size=32, disc_updates_per_round=3,
                checkpoint_every_steps=128)
    base.update(changes)
    return GaifoConfig(**base)


def _envs(n: int, max_steps: int = 20, y_limit: float = 1.0):
    return [lambda: LatentLineEnv(max_steps=max_steps, y_limit=y_limit) for _ in range(n)]


def _reference_gae(rewards, values, episode_starts, last_values, last_dones, gamma, lam):
    """Textbook GAE(lambda), written out independently of SB3 to check its buffer."""
    n_steps = len(rewards)
    adv = np.zeros_like(rewards)
    running = np.zeros(rewards.shape[1])
    for t in reversed(range(n_steps)):
        if t == n_steps - 1:
            nonterminal, next_v = 1.0 - last_dones, last_values
        else:
            nonterminal, next_v = 1.0 - episode_starts[t + 1], values[t + 1]
        delta = rewards[t] + gamma * next_v * nonterminal - values[t]
        running = delta + gamma * lam * nonterminal * running
        adv[t] = running
    return adv


class _RecordingPPO(PPO):
    """PPO that records, at the start of each update, exactly what the update will consume."""

    seen: list = []

    def train(self) -> None:
        buf = self.rollout_buffer
        with torch.no_grad():
            last_v = self.policy.predict_values(self.policy.obs_to_tensor(self._last_obs)[0]).numpy().ravel()
        self.seen.append({k: getattr(buf, k).copy() for k in ("rewards", "advantages", "returns", "values",
                                                              "episode_starts", "observations")}
                         | {"last_values": last_v, "last_dones": self._last_episode_starts.astype(np.float32)})
        super().train()


def _capture_rounds(monkeypatch) -> list:
    """Patch the trainer's round callback to record, after each round, what it relabelled and why."""
    captured = []

    class Capturing(relabel.GaifoRoundCallback):
        def _on_rollout_end(self):
            before = self.model.rollout_buffer.rewards.copy()
            super()._on_rollout_end()
            n = self.model.n_steps
            step_reward = self.disc.reward(self.rollout_transitions()).reshape(n, -1)
            tail_value = np.zeros_like(step_reward)
            for (t, i), tail in self._tails.items():
                rewards = self.disc.reward(tail)
                tail_value[t, i] = (fixed_length_value(rewards, self.config.gamma) if self.fixed_length
                                    else absorbing_value(rewards, self.config.gamma))
            captured.append({"bootstrap": before - self._env_rewards, "step_reward": step_reward,
                             "tail_value": tail_value, "tails": dict(self._tails),
                             "windows": self._windows.copy(), "next_z": self._next_z.copy(),
                             "env_rewards": self._env_rewards.copy(), "dones": self._dones.copy()})

    monkeypatch.setattr("algorithms.gaifo.train.GaifoRoundCallback", Capturing)
    return captured


@pytest.mark.parametrize(("absorbing", "mode"), [(True, "dac"), (True, "fixed_length"), (False, "dac")])
def test_relabelled_rewards_drive_the_advantages_ppo_uses(tmp_path, monkeypatch, absorbing, mode):
    torch.set_num_threads(1)
    captured = _capture_rounds(monkeypatch)
    _RecordingPPO.seen = []
    cfg = _config(total_steps=128, absorbing=absorbing, absorbing_mode=mode, max_episode_steps=20)
    expert = expert_transitions([expert_latents()])
    # |p_y| > 0.35 ends some episodes by termination (crash-like), the others truncate at 20 steps
    train_gaifo_on_envs(cfg, _envs(2, max_steps=20, y_limit=0.35), expert, LATENT, tmp_path, seed=0,
                        progress=False, ppo_class=_RecordingPPO)
    assert len(_RecordingPPO.seen) == len(captured) == 1
    seen, cap = _RecordingPPO.seen[0], captured[0]
    # truncations happened (20-step episodes in 64-step rollouts) and carry SB3's value bootstrap
    truncated = np.abs(cap["bootstrap"]) > 1e-6
    assert truncated.any()
    terminated = cap["dones"] & ~truncated
    assert terminated.any()
    if absorbing:  # every termination, and nothing else, pays the absorbing tail
        assert set(cap["tails"]) == set(zip(*np.nonzero(terminated), strict=True))
        assert np.all(cap["tail_value"][terminated] != 0)
        for (t, i), tail in cap["tails"].items():  # fixed_length: T - t windows; dac: m + 1 = 3
            start = max(s for s in range(t + 1) if s == 0 or seen["episode_starts"][s, i])
            assert len(tail) == (20 - (t - start + 1) if mode == "fixed_length" else 3)
    else:
        assert not cap["tails"]
    np.testing.assert_allclose(seen["rewards"], cap["step_reward"] + cap["tail_value"] + cap["bootstrap"],
                               rtol=1e-5, atol=1e-5)
    assert np.abs(seen["rewards"] - cap["env_rewards"])[~truncated].min() > 1.0  # env reward (>= 4.9) gone
    expected = _reference_gae(seen["rewards"], seen["values"], seen["episode_starts"], seen["last_values"],
                              seen["last_dones"], cfg.gamma, cfg.gae_lambda)
    np.testing.assert_allclose(seen["advantages"], expected, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(seen["returns"], expected + seen["values"], rtol=1e-4, atol=1e-5)
    stale = _reference_gae(cap["env_rewards"] + cap["bootstrap"], seen["values"],
                           seen["episode_starts"], seen["last_values"], seen["last_dones"], cfg.gamma,
                           cfg.gae_lambda)
    assert np.abs(seen["advantages"] - stale).max() > 1.0
    # z_{t+1} is the next step's z_t within an episode; at episode ends it is the terminal obs, not the reset
    obs_z = seen["observations"][:, :, :LATENT]
    starts = seen["episode_starts"][1:].astype(bool)
    np.testing.assert_array_equal(cap["next_z"][:-1][~starts], obs_z[1:][~starts])
    assert not np.allclose(cap["next_z"][:-1][starts], obs_z[1:][starts])
    # each window is the policy's state (z_t, z_{t-1}) plus z_{t+1}: (z_{t-1}, z_t, z_{t+1})
    w = cap["windows"]
    np.testing.assert_array_equal(w[:, :, 2], cap["next_z"])
    np.testing.assert_array_equal(w[:, :, 1], obs_z)
    np.testing.assert_array_equal(w[:, :, 0], seen["observations"][:, :, LATENT : 2 * LATENT])


def test_ground_truth_switch_trains_ppo_on_the_env_reward(tmp_path, monkeypatch):
    torch.set_num_threads(1)
    captured = _capture_rounds(monkeypatch)
    _RecordingPPO.seen = []
    cfg = _config(total_steps=128, reward_source="ground_truth")
    model, meta = train_gaifo_on_envs(cfg, _envs(2), expert_transitions([expert_latents()]), LATENT, tmp_path,
                                      seed=0, progress=False, ppo_class=_RecordingPPO)
    seen, cap = _RecordingPPO.seen[0], captured[0]
    np.testing.assert_allclose(seen["rewards"], cap["env_rewards"] + cap["bootstrap"], rtol=1e-6)
    assert seen["rewards"].min() > 4.0  # the stand-in's task reward (5 + progress), not a D reward
    header = (tmp_path / "logs" / "progress.csv").read_text().splitlines()[0].split(",")
    assert "gaifo/disc_loss" not in header and "gaifo/reward_mean" in header


def test_run_records_logs_best_selection_and_resumes(tmp_path):
    torch.set_num_threads(1)
    expert = expert_transitions([expert_latents()])
    cfg = _config(total_steps=256)
    model, meta = train_gaifo_on_envs(cfg, _envs(2), expert, LATENT, tmp_path, seed=1, progress=False)
    assert meta["selected"] == "best" and meta["best_by"] == "deterministic_return"
    assert set(META_KEYS) <= set(meta) and json.loads((tmp_path / "meta.json").read_text())["best_step"] == meta["best_step"]
    best = json.loads((tmp_path / "best" / "meta.json").read_text())
    assert best["best_step"] == meta["best_step"] and np.isfinite(best["best_return"])
    header = (tmp_path / "logs" / "progress.csv").read_text().splitlines()[0].split(",")
    for key in ("gaifo/disc_loss", "gaifo/disc_acc_expert", "gaifo/disc_acc_agent", "gaifo/reward_mean",
                "gaifo/ep_len_mean", "gaifo/disc_return_mean"):
        assert key in header
    assert list((tmp_path / "logs" / "tb").rglob("events.out.tfevents*"))
    ckpt = latest_checkpoint(tmp_path / "checkpoints")
    # rollouts of 128 steps start at 0 and 128; a checkpoint is due at the 128-step rollout start
    assert ckpt is not None and ckpt.model_path.name == "gaifo_128_steps.zip"
    rows_before = len((tmp_path / "logs" / "progress.csv").read_text().splitlines())

    # resume: a longer budget continues from the newest checkpoint instead of starting over
    cfg2 = _config(total_steps=384)
    _, meta2 = train_gaifo_on_envs(cfg2, _envs(2), expert, LATENT, tmp_path, seed=1, progress=False)
    assert meta2["resumed_from"] == str(ckpt.model_path)
    assert meta2["total_steps"] == 384
    # 384 - 128 = two more rounds, appended to the same progress.csv; the first run's row of round 256 (logged
    # after the 128-step checkpoint) is dropped on resume, so it is not there twice
    assert len((tmp_path / "logs" / "progress.csv").read_text().splitlines()) == rows_before - 1 + 2
    disc_before = torch.load(ckpt.extra_path, weights_only=False)["extra"]["disc"]["net"]
    disc_after = torch.load(tmp_path / "final" / "model.disc.pt", weights_only=False)["disc"]["net"]
    assert any(not torch.equal(disc_before[k], disc_after[k]) for k in disc_before)


def test_wrong_env_count_and_obs_size_fail_clearly(tmp_path):
    expert = expert_transitions([expert_latents()])
    with pytest.raises(ValueError, match="n_envs"):
        train_gaifo_on_envs(_config(), _envs(3), expert, LATENT, tmp_path, seed=0, progress=False)
    big = 3 * LATENT
    with pytest.raises(ValueError, match="LatentHistoryWrapper"):
        train_gaifo_on_envs(_config(), _envs(2), expert_transitions([np.zeros((5, big))]), big, tmp_path,
                            seed=0, progress=False)


def test_resume_restores_ppo_and_discriminator_exactly(tmp_path):
    torch.set_num_threads(1)
    expert = expert_transitions([expert_latents()])
    train_gaifo_on_envs(_config(total_steps=384), _envs(2), expert, LATENT, tmp_path, seed=3, progress=False)
    ckpt = latest_checkpoint(tmp_path / "checkpoints")
    assert ckpt.steps == 256  # rollout starts at 128 and 256 were due; keep_last=2 keeps both
    saved = torch.load(ckpt.extra_path, weights_only=False)["extra"]
    # killed after that checkpoint, before final/ was written, with its budget already reached: load the
    # newest checkpoint, train nothing, write it out as final (a complete final/ would be reloaded instead)
    shutil.rmtree(tmp_path / "final")
    _, meta = train_gaifo_on_envs(_config(total_steps=256), _envs(2), expert, LATENT, tmp_path, seed=3,
                                  progress=False)
    assert meta["resumed_from"] == str(ckpt.model_path) and meta["total_steps"] == 256
    final = torch.load(tmp_path / "final" / "model.disc.pt", weights_only=False)
    for key, value in saved["disc"]["net"].items():
        assert torch.equal(final["disc"]["net"][key], value), key
    assert final["disc"]["rng"] == saved["disc"]["rng"]
    assert final["bookkeeping"]["best_step"] == saved["bookkeeping"]["best_step"]
    ppo_ckpt = PPO.load(ckpt.model_path, device="cpu").policy.state_dict()
    ppo_final = PPO.load(tmp_path / "final" / "model.zip", device="cpu").policy.state_dict()
    assert all(torch.equal(ppo_ckpt[k], ppo_final[k]) for k in ppo_ckpt)


def test_resumed_run_ends_with_the_uninterrupted_run_weights(tmp_path):
    """GAIfO resumes exactly: a run killed right after its 128-step checkpoint (episodes of 20 steps
    straddle it) and resumed ends with the very PPO weights, discriminator and selection of a run that
    was never interrupted."""
    torch.set_num_threads(1)
    expert = expert_transitions([expert_latents()])
    full, resumed = tmp_path / "full", tmp_path / "resumed"
    train_gaifo_on_envs(_config(total_steps=384), _envs(2, max_steps=20), expert, LATENT, full, seed=5, progress=False)
    shutil.copytree(full / "checkpoints", resumed / "checkpoints")
    shutil.copy(full / "written.json", resumed / "written.json")  # the run's record of the files it wrote
    for path in (resumed / "checkpoints").glob("gaifo_256_steps*"):
        path.unlink()  # as if killed after the first checkpoint
    assert latest_checkpoint(resumed / "checkpoints").steps == 128
    _, meta = train_gaifo_on_envs(_config(total_steps=384), _envs(2, max_steps=20), expert, LATENT, resumed, seed=5,
                                  progress=False)
    assert meta["resumed_from"].endswith("gaifo_128_steps.zip")
    a = PPO.load(full / "final" / "model.zip", device="cpu").policy.state_dict()
    b = PPO.load(resumed / "final" / "model.zip", device="cpu").policy.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    da = torch.load(full / "final" / "model.disc.pt", weights_only=True)
    db = torch.load(resumed / "final" / "model.disc.pt", weights_only=True)
    assert all(torch.equal(da["disc"]["net"][k], db["disc"]["net"][k]) for k in da["disc"]["net"])
    assert da["bookkeeping"] == db["bookkeeping"]


def test_deterministic_selection_keeps_the_best_mean_action_policy_and_resumes_exactly(tmp_path):
    """best_by=deterministic_return: the kept policy's score is what its mean action earns from the fixed
    spawns (replayed here), and a run killed after a checkpoint ends with the same selection."""
    from algorithms.gaifo.selection import DeterministicSelector, selection_seeds

    torch.set_num_threads(1)
    expert = expert_transitions([expert_latents()])
    cfg = _config(total_steps=384, best_by="deterministic_return")
    full, resumed = tmp_path / "full", tmp_path / "resumed"
    _, meta = train_gaifo_on_envs(cfg, _envs(2), expert, LATENT, full, seed=5, progress=False)
    assert meta["best_by"] == "deterministic_return" and meta["selected"] == "best"
    header = (full / "logs" / "progress.csv").read_text().splitlines()[0].split(",")
    assert "gaifo/selection_return" in header
    best = json.loads((full / "best" / "meta.json").read_text())
    assert best["episodes_averaged"] == 2 and "deterministic" in best["selection"]
    replay = DeterministicSelector(_envs(2), selection_seeds(5, ["env0", "env1"]))
    kept = PPO.load(full / "best" / "model.zip", device="cpu")
    assert replay.score(kept)[0] == pytest.approx(best["best_return"], abs=1e-9)
    assert replay.score(kept)[0] == replay.score(kept)[0]  # the same spawns every time
    replay.close()

    shutil.copytree(full / "checkpoints", resumed / "checkpoints")
    shutil.copy(full / "written.json", resumed / "written.json")  # the run's record of the files it wrote
    for path in (resumed / "checkpoints").glob("gaifo_256_steps*"):
        path.unlink()
    _, meta2 = train_gaifo_on_envs(cfg, _envs(2), expert, LATENT, resumed, seed=5, progress=False)
    assert meta2["resumed_from"].endswith("gaifo_128_steps.zip")
    assert (meta2["best_step"], meta2["best_return"]) == (meta["best_step"], meta["best_return"])


def test_selection_spawns_are_not_the_harness_evaluation_spawns():
    from algorithms.gaifo.selection import selection_seeds
    from benchmarks.experiment.spawns import eval_seeds

    worlds = ["voila/Road-01-v0", "voila/Road-02-v0"]
    for seed in range(5):
        chosen = selection_seeds(seed, worlds)
        assert len(set(chosen)) == 2 and chosen == selection_seeds(seed, worlds)
        for spawns in ("per-seed", "common"):
            assert not set(chosen) & {s for w in worlds for s in eval_seeds(seed, w, 50, spawns)}
