"""Discriminator: learns separable transition sets, rewards expert-like transitions, validates input."""

import numpy as np
import pytest
import torch

from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.discriminator import (
    DiscriminatorTrainer,
    consecutive_pairs,
    reward_from_logits,
)
from core.config import ConfigError

LATENT = 8


def _sets(seed: int, n: int = 400):
    """Expert moves +0.5 per step along every latent axis; the agent moves -0.5 (same start states)."""
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(n, LATENT)).astype(np.float32)
    expert = (z, z + 0.5)
    agent = (z[::-1].copy(), z[::-1] - 0.5)
    return expert, agent


@pytest.mark.parametrize("gradient_penalty,spectral_norm", [(0.0, False), (10.0, False), (0.0, True)])
def test_separable_sets_reach_high_accuracy(gradient_penalty, spectral_norm):
    torch.set_num_threads(1)
    (ez, ez1), (az, az1) = _sets(0)
    cfg = GaifoConfig(disc_batch_size=64, disc_net_arch=(64, 64), gradient_penalty=gradient_penalty,
                      spectral_norm=spectral_norm, disc_learning_rate=1e-3)
    trainer = DiscriminatorTrainer(LATENT, ez, ez1, cfg, seed=0)
    before = trainer.update(az, az1, n_updates=1)
    trainer.update(az, az1, n_updates=300)
    # held-out transitions drawn from the same two rules
    (tz, tz1), (uz, uz1) = _sets(1, n=200)
    acc_expert = float((trainer.logits(tz, tz1) > 0).mean())
    acc_agent = float((trainer.logits(uz, uz1) < 0).mean())
    assert acc_expert > 0.95 and acc_agent > 0.95, (acc_expert, acc_agent)
    after = trainer.update(az, az1, n_updates=5)
    assert after["loss"] < before["loss"]
    assert after["acc_expert"] > 0.9 and after["acc_agent"] > 0.9


def test_reward_higher_for_expert_like_transitions():
    torch.set_num_threads(1)
    (ez, ez1), (az, az1) = _sets(2)
    for transform in ("softplus", "logit", "log_d"):
        cfg = GaifoConfig(disc_batch_size=64, disc_net_arch=(64,), reward_transform=transform,
                          disc_learning_rate=1e-3)
        trainer = DiscriminatorTrainer(LATENT, ez, ez1, cfg, seed=3)
        trainer.update(az, az1, n_updates=200)
        (tz, tz1), (uz, uz1) = _sets(4, n=100)
        r_expert, r_agent = trainer.reward(tz, tz1), trainer.reward(uz, uz1)
        assert r_expert.dtype == np.float32 and r_expert.shape == (100,)
        # nearly every expert-like transition out-earns the typical agent transition
        assert (r_expert > np.median(r_agent)).mean() > 0.95, transform
        # an in-between transition (standing still) earns in-between reward
        r_still = trainer.reward(tz, tz)
        assert r_agent.mean() < r_still.mean() < r_expert.mean()


def test_reward_transforms_match_their_formulas():
    logits = torch.tensor([-3.0, 0.0, 2.0])
    d = torch.sigmoid(logits)
    torch.testing.assert_close(reward_from_logits(logits, "softplus"), -torch.log(1 - d))
    torch.testing.assert_close(reward_from_logits(logits, "log_d"), torch.log(d))
    torch.testing.assert_close(reward_from_logits(logits, "logit"), torch.log(d) - torch.log(1 - d))
    with pytest.raises(ValueError, match="reward_transform"):
        reward_from_logits(logits, "exp")


def test_same_seed_same_discriminator():
    (ez, ez1), (az, az1) = _sets(5)
    cfg = GaifoConfig(disc_batch_size=32, disc_net_arch=(32,))
    outs = []
    for _ in range(2):
        trainer = DiscriminatorTrainer(LATENT, ez, ez1, cfg, seed=7)
        trainer.update(az, az1, n_updates=10)
        outs.append(trainer.logits(az[:5], az1[:5]))
    np.testing.assert_array_equal(outs[0], outs[1])


def test_bad_inputs_fail_clearly():
    with pytest.raises(ValueError, match="at least two frames"):
        consecutive_pairs(np.zeros((1, LATENT)))
    z, z1 = consecutive_pairs(np.arange(12, dtype=np.float32).reshape(3, 4))
    np.testing.assert_array_equal(z1[0], z[1])
    with pytest.raises(ValueError, match="encoder"):
        DiscriminatorTrainer(LATENT, np.zeros((4, 3)), np.zeros((4, 3)), GaifoConfig(), seed=0)
    with pytest.raises(ConfigError, match="reward_transform"):
        GaifoConfig(reward_transform="exp")
    with pytest.raises(ConfigError, match="batch_size"):
        GaifoConfig(n_envs=3, n_steps=100, batch_size=64)
    cfg = GaifoConfig()
    cfg.override("disc_net_arch", "64,64")
    assert cfg.disc_net_arch == (64, 64)
