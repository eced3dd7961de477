"""Discriminator: learns separable transition sets, rewards expert-like transitions, validates input."""

import numpy as np
import pytest
import torch

from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.discriminator import (
    DiscriminatorTrainer,
    RunningNorm,
    consecutive_pairs,
    reward_from_logits,
)
from algorithms.gaifo.transitions import Transitions
from core.config import ConfigError

LATENT = 8


def _windows(z: np.ndarray, step: float) -> Transitions:
    """Three-frame windows (z - step, z, z + step): float [N, 3, L]."""
    w = np.stack([z - step, z, z + step], axis=1)
    return Transitions(w, np.zeros(w.shape[:2], dtype=bool))


def _sets(seed: int, n: int = 400):
    """Expert moves +0.5 per step along every latent axis; the agent moves -0.5 (same start states)."""
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(n, LATENT)).astype(np.float32)
    return _windows(z, 0.5), _windows(z[::-1].copy(), -0.5)


@pytest.mark.parametrize("gradient_penalty,spectral_norm", [(0.0, False), (10.0, False), (0.0, True)])
def test_separable_sets_reach_high_accuracy(gradient_penalty, spectral_norm):
    torch.set_num_threads(1)
    expert, agent = _sets(0)
    cfg = GaifoConfig(disc_batch_size=64, disc_net_arch=(64, 64), gradient_penalty=gradient_penalty,
                      spectral_norm=spectral_norm, disc_learning_rate=1e-3)
    trainer = DiscriminatorTrainer(LATENT, expert, cfg, seed=0)
    before = trainer.update(agent, n_updates=1)
    trainer.update(agent, n_updates=300)
    # held-out transitions drawn from the same two rules
    test_expert, test_agent = _sets(1, n=200)
    acc_expert = float((trainer.logits(test_expert) > 0).mean())
    acc_agent = float((trainer.logits(test_agent) < 0).mean())
    assert acc_expert > 0.95 and acc_agent > 0.95, (acc_expert, acc_agent)
    after = trainer.update(agent, n_updates=5)
    assert after["loss"] < before["loss"]
    assert after["acc_expert"] > 0.9 and after["acc_agent"] > 0.9


def test_reward_higher_for_expert_like_transitions():
    torch.set_num_threads(1)
    expert, agent = _sets(2)
    for transform in ("softplus", "logit", "log_d"):
        cfg = GaifoConfig(disc_batch_size=64, disc_net_arch=(64,), reward_transform=transform,
                          disc_learning_rate=1e-3)
        trainer = DiscriminatorTrainer(LATENT, expert, cfg, seed=3)
        trainer.update(agent, n_updates=200)
        test_expert, test_agent = _sets(4, n=100)
        r_expert, r_agent = trainer.reward(test_expert), trainer.reward(test_agent)
        assert r_expert.dtype == np.float32 and r_expert.shape == (100,)
        # nearly every expert-like transition out-earns the typical agent transition
        assert (r_expert > np.median(r_agent)).mean() > 0.95, transform
        # an in-between transition (standing still) earns in-between reward
        r_still = trainer.reward(_windows(test_expert.z[:, 1], 0.0))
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
    expert, agent = _sets(5)
    cfg = GaifoConfig(disc_batch_size=32, disc_net_arch=(32,))
    outs = []
    for _ in range(2):
        trainer = DiscriminatorTrainer(LATENT, expert, cfg, seed=7)
        trainer.update(agent, n_updates=10)
        outs.append(trainer.logits(agent[:5]))
    np.testing.assert_array_equal(outs[0], outs[1])


def test_bad_inputs_fail_clearly():
    with pytest.raises(ValueError, match="at least two frames"):
        consecutive_pairs(np.zeros((1, LATENT)))
    z, z1 = consecutive_pairs(np.arange(12, dtype=np.float32).reshape(3, 4))
    np.testing.assert_array_equal(z1[0], z[1])
    with pytest.raises(ValueError, match="encoder"):
        DiscriminatorTrainer(LATENT, Transitions(np.zeros((4, 3, 3)), np.zeros((4, 3))), GaifoConfig(), seed=0)
    with pytest.raises(ValueError, match="disc_frames"):
        DiscriminatorTrainer(LATENT, _sets(0)[0], GaifoConfig(), seed=0).logits(Transitions(
            np.zeros((2, 2, LATENT)), np.zeros((2, 2))))
    with pytest.raises(ConfigError, match="reward_transform"):
        GaifoConfig(reward_transform="exp")
    with pytest.raises(ConfigError, match="batch_size"):
        GaifoConfig(n_envs=3, n_steps=100, batch_size=64)
    cfg = GaifoConfig()
    cfg.override("disc_net_arch", "64,64")
    assert cfg.disc_net_arch == (64, 64)


def test_running_norm_matches_numpy_over_batches():
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 0.1, size=(n, 4)) for n in (5, 17, 40)]
    norm = RunningNorm(4, eps=0.0)
    for b in batches:
        norm.update(torch.as_tensor(b))
    data = np.concatenate(batches)
    np.testing.assert_allclose(norm.mean.numpy(), data.mean(0), rtol=1e-10)
    np.testing.assert_allclose((norm.m2 / norm.count).numpy(), data.var(0), rtol=1e-8)
    out = norm(torch.as_tensor(data, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(out.mean(0), 0.0, atol=1e-4)
    np.testing.assert_allclose(out.std(0), 1.0, atol=1e-4)


def test_training_standardises_inputs_and_absorbing_slots_are_flagged_zeros():
    expert, agent = _sets(6)
    expert.z[:] = 0.12 * expert.z + 5.0  # raw-latent-like scale: small spread, far from 0
    agent.z[:] = 0.12 * agent.z + 5.0
    trainer = DiscriminatorTrainer(LATENT, expert, GaifoConfig(disc_batch_size=64, disc_net_arch=(32,)), seed=0)
    trainer.update(agent, n_updates=20)
    both = Transitions.concat([expert, agent])
    x = trainer.net.features(torch.as_tensor(both.z), torch.as_tensor(both.absorbing)).detach().numpy()
    latent_part = x[:, : 3 * LATENT]
    assert abs(latent_part.mean()) < 0.1 and 0.8 < latent_part.std() < 1.2  # not 5.0 and 0.12
    tail = Transitions(expert.z[:2], np.array([[False, False, True], [True, True, True]]))
    xt = trainer.net.features(torch.as_tensor(tail.z), torch.as_tensor(tail.absorbing)).detach().numpy()
    np.testing.assert_array_equal(xt[0, 2 * LATENT : 3 * LATENT], 0.0)
    np.testing.assert_array_equal(xt[:, 3 * LATENT :], [[0, 0, 1], [1, 1, 1]])
    assert np.abs(xt[0, :LATENT]).max() > 0  # real slots keep their (standardised) latent


def _held_out_logit_spread(min_accuracy: float, **config) -> float:
    """Median expert logit minus median agent logit on held-out windows of the two separable rules, after 300
    updates of an unpenalised D with ``config``; asserts D still tells them apart (``min_accuracy``)."""
    torch.set_num_threads(1)
    expert, agent = _sets(0)
    cfg = GaifoConfig(disc_batch_size=64, disc_net_arch=(64, 64), gradient_penalty=0.0, disc_learning_rate=1e-3,
                      **config)
    trainer = DiscriminatorTrainer(LATENT, expert, cfg, seed=0)
    trainer.update(agent, n_updates=300)
    test_expert, test_agent = _sets(1, n=200)
    le, la = trainer.logits(test_expert), trainer.logits(test_agent)
    assert (le > 0).mean() > min_accuracy and (la < 0).mean() > min_accuracy, (config, le.mean(), la.mean())
    return float(np.median(le) - np.median(la))


def test_label_smoothing_bounds_the_logits_of_separable_sets():
    """Hard labels let D's logits grow far past the smoothed BCE optimum log((1 - eps) / eps) = 2.2 (eps 0.1);
    smoothed labels keep the held-out logits near it (so the reward cannot saturate), still correctly signed."""
    spread = {eps: _held_out_logit_spread(0.95, disc_label_smoothing=eps) for eps in (0.0, 0.1)}
    optimum = 2 * np.log(0.9 / 0.1)
    assert abs(spread[0.1] - optimum) < 0.25 * optimum, spread
    assert spread[0.0] > 2 * optimum, spread
    with pytest.raises(ConfigError, match="disc_label_smoothing"):
        GaifoConfig(disc_label_smoothing=0.5).validate()


def _paced(seed: int, n: int, step: float) -> Transitions:
    """Windows moving ``step`` per frame along a fixed direction from spread-out positions (std 1)."""
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(n, LATENT)).astype(np.float32)
    return _windows(z, step * np.ones(LATENT, np.float32) / np.sqrt(LATENT))


def test_motion_features_are_the_first_latent_and_standardised_differences():
    expert, agent = _paced(0, 300, 0.3), _paced(1, 300, 0.1)
    cfg = GaifoConfig(disc_batch_size=64, disc_net_arch=(32,), disc_motion_features=True)
    trainer = DiscriminatorTrainer(LATENT, expert, cfg, seed=0)
    trainer.update(agent, n_updates=20)
    both = Transitions.concat([expert, agent])
    x = trainer.net.features(torch.as_tensor(both.z), torch.as_tensor(both.absorbing)).detach().numpy()
    assert x.shape == (600, 3 * LATENT + 3)
    deltas = x[:, LATENT : 3 * LATENT]
    assert 0.8 < deltas.std() < 1.2  # raw differences have std ~0.035 here: now on a unit scale
    # the differences of expert (0.3) and agent (0.1) windows land on opposite sides of their mean
    assert deltas[:300].mean() > 0.5 and deltas[300:].mean() < -0.5
    tail = Transitions(expert.z[:2], np.array([[False, False, True], [False, True, True]]))
    xt = trainer.net.features(torch.as_tensor(tail.z), torch.as_tensor(tail.absorbing)).detach().numpy()
    assert np.abs(xt[0, LATENT : 2 * LATENT]).max() > 0  # z_1 - z_0: both real
    np.testing.assert_array_equal(xt[0, 2 * LATENT : 3 * LATENT], 0.0)  # touches the absorbing slot
    np.testing.assert_array_equal(xt[1, LATENT:3 * LATENT], 0.0)
    with pytest.raises(ConfigError, match="disc_motion_features"):
        GaifoConfig(disc_motion_features=True, disc_input_norm=False).validate()


def test_motion_features_let_a_penalised_discriminator_tell_pace_apart():
    """A pace gap of 0.2 per step on positions spread by 1 (a car crawling at a third of the expert's pace): with the gradient
    penalty, D on standardised latents barely separates it in 150 updates; on motion features it does."""
    torch.set_num_threads(1)
    expert, agent = _paced(0, 400, 0.3), _paced(1, 400, 0.1)
    test_expert, test_agent = _paced(2, 200, 0.3), _paced(3, 200, 0.1)
    accuracy = {}
    for motion in (False, True):
        cfg = GaifoConfig(disc_batch_size=64, disc_net_arch=(64, 64), disc_learning_rate=1e-3,
                          disc_motion_features=motion)
        trainer = DiscriminatorTrainer(LATENT, expert, cfg, seed=0)
        trainer.update(agent, n_updates=150)
        accuracy[motion] = 0.5 * float((trainer.logits(test_expert) > 0).mean() + (trainer.logits(test_agent) < 0).mean())
    assert accuracy[True] > 0.9, accuracy
    assert accuracy[True] > accuracy[False] + 0.1, accuracy


def test_instance_noise_touches_only_real_latents_and_softens_a_separable_boundary():
    """``disc_input_noise_std``: Gaussian noise on the standardised latents of real slots in D's updates only
    (flags and absorbing slots exact, rewards noise-free); on separable sets D still tells them apart, but
    with smaller held-out logits than without noise."""
    torch.set_num_threads(1)
    expert, agent = _sets(0)
    trainer = DiscriminatorTrainer(LATENT, expert, GaifoConfig(disc_input_noise_std=1.0), seed=0)
    absorbing = torch.zeros((4000, 3), dtype=torch.bool)
    absorbing[:, 2] = True
    x = torch.zeros((4000, 3 * LATENT + 3))
    x[:, 3 * LATENT + 2] = 1.0
    noisy = trainer._noisy(x, absorbing).numpy()
    assert 0.95 < noisy[:, : 2 * LATENT].std() < 1.05 and abs(noisy[:, : 2 * LATENT].mean()) < 0.02
    np.testing.assert_array_equal(noisy[:, 2 * LATENT :], x[:, 2 * LATENT :].numpy())  # absorbing slot + flags
    plain = DiscriminatorTrainer(LATENT, expert, GaifoConfig(), seed=0)
    assert plain._noisy(x, absorbing) is x  # 0 = no noise, no RNG draw
    spread = {std: _held_out_logit_spread(0.9, disc_input_noise_std=std) for std in (0.0, 1.0)}
    assert spread[1.0] < 0.9 * spread[0.0], spread  # measured 12.0 vs 16.4
    with pytest.raises(ConfigError, match="disc_input_noise_std"):
        GaifoConfig(disc_input_noise_std=-0.1).validate()
