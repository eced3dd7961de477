"""gaifo-sac's replay buffer: the rewards of sampled transitions come from the discriminator as it is at
sampling time (a D changed between two samples changes them), a termination's reward includes its
absorbing tail, the env's own reward is never kept; the new GAIfO fields leave old config hashes alone.
"""

import gymnasium as gym
import numpy as np
import pytest
import torch

from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.discriminator import DiscriminatorTrainer
from algorithms.gaifo.sac import DiscriminatorReplayBuffer, GaifoSacConfig, tail_value, transition_windows
from algorithms.gaifo.train import expert_transitions
from algorithms.gaifo.transitions import Transitions, fixed_length_tail, fixed_length_value
from algorithms.voila.config import VoilaConfig

L = 6


def _buffer(cfg: GaifoSacConfig, disc: DiscriminatorTrainer, time_limit: int = 10) -> DiscriminatorReplayBuffer:
    space = gym.spaces.Box(-np.inf, np.inf, (2 * L + 2,), np.float32)
    buffer = DiscriminatorReplayBuffer(64, space, gym.spaces.Box(-1, 1, (2,), np.float32), device="cpu")
    buffer.attach(disc, cfg, L, time_limit, keep_frames=False)
    return buffer


def _fill(buffer: DiscriminatorReplayBuffer, n: int, seed: int = 0, crash_at: int | None = None) -> None:
    rng = np.random.default_rng(seed)
    z_prev = z = rng.normal(size=L).astype(np.float32)
    for t in range(n):
        z_next = z + rng.normal(scale=0.3, size=L).astype(np.float32)
        obs = np.concatenate([z, z_prev, np.zeros(2, np.float32)])[None]
        nxt = np.concatenate([z_next, z, np.zeros(2, np.float32)])[None]
        done = t == crash_at
        info = {"episode": {"l": t + 1, "r": 0.0}} if done else {}
        buffer.add(obs, nxt, np.zeros((1, 2), np.float32), np.array([7.0]), np.array([done]), [info])
        z_prev, z = z, z_next


def test_gaifo_sac_samples_rewards_from_the_current_discriminator():
    torch.set_num_threads(1)
    cfg = GaifoSacConfig(sac=VoilaConfig(), disc=GaifoConfig(disc_batch_size=16, disc_net_arch=(16,)))
    expert = expert_transitions([np.random.default_rng(5).normal(size=(20, L)).astype(np.float32)])
    disc = DiscriminatorTrainer(L, expert, cfg.disc, seed=0)
    buffer = _buffer(cfg, disc)
    _fill(buffer, 30, crash_at=29)
    assert np.all(buffer.rewards[:30] == 0.0)  # the env's reward (7) is never kept
    batch = np.arange(30)
    np.random.seed(0)
    before = buffer._get_samples(batch).rewards.numpy().ravel()
    windows = transition_windows(buffer.observations[:30, 0], buffer.next_observations[:30, 0], L, 3)
    want = disc.reward(Transitions(windows, np.zeros((30, 3), bool)))
    assert np.allclose(before[:29], want[:29], atol=1e-5)
    # the crash step also earns its fixed-length absorbing tail (time limit 10 - episode length 30 -> 0 steps;
    # with a longer limit the tail's discounted rewards)
    assert np.isclose(before[29], want[29], atol=1e-5)
    agent, _ = buffer.agent_data()
    disc.update(agent, n_updates=20)  # D changes between the two samples
    np.random.seed(0)
    after = buffer._get_samples(batch).rewards.numpy().ravel()
    assert not np.allclose(before, after)
    assert np.allclose(after[:29], disc.reward(Transitions(windows, np.zeros((30, 3), bool)))[:29], atol=1e-5)


def test_gaifo_sac_terminal_reward_includes_the_absorbing_tail():
    cfg = GaifoSacConfig(sac=VoilaConfig(), disc=GaifoConfig(disc_batch_size=16, disc_net_arch=(16,)))
    expert = expert_transitions([np.random.default_rng(6).normal(size=(20, L)).astype(np.float32)])
    disc = DiscriminatorTrainer(L, expert, cfg.disc, seed=0)
    buffer = _buffer(cfg, disc, time_limit=50)
    _fill(buffer, 12, crash_at=11)
    assert buffer.terminal[11, 0] and buffer.remaining[11, 0] == 50 - 12
    windows = transition_windows(buffer.observations[:12, 0], buffer.next_observations[:12, 0], L, 3)
    step = disc.reward(Transitions(windows, np.zeros((12, 3), bool)))
    tail = fixed_length_tail(windows[11], 38, 3, 1)
    want = step[11] + fixed_length_value(disc.reward(tail), cfg.sac.gamma)
    got = buffer.rewards_of(buffer.observations[11:12, 0], buffer.next_observations[11:12, 0], np.array([True]),
                            np.array([38]))
    assert np.isclose(got[0], want, atol=1e-4)
    agent, _ = buffer.agent_data()
    assert len(agent) == 12 + 38  # every window plus the crash's T - t absorbing windows
    assert np.isclose(tail_value(np.array([1.0, 2.0, 3.0]), 4, 0.5), 0.5 * 1 + 0.25 * 2 + 0.125 * 3 + 0.0625 * 3)


def test_gaifo_sac_refuses_windows_one_transition_cannot_hold():
    from core.config import ConfigError

    with pytest.raises(ConfigError, match="stride"):
        GaifoSacConfig(sac=VoilaConfig(), disc=GaifoConfig(disc_frame_stride=2)).validate()


def test_new_gaifo_fields_leave_the_config_hash_as_it_was():
    from benchmarks.experiment.profiles import resolve_config

    config = resolve_config("standard")
    hashed = config.hash_dict()["gaifo"]
    for name in ("disc_shift_px", "disc_brightness", "disc_contrast", "n_demos", "sac_disc_every_steps"):
        assert name not in hashed
    before = config.content_hash()
    config.override("gaifo.disc_shift_px", 4)
    assert config.content_hash() != before
