"""Motion-aware windows and DAC absorbing tails: what the discriminator is shown, step by step."""

import numpy as np
import pytest

from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.transitions import (
    Transitions,
    WindowHistory,
    absorbing_tail,
    absorbing_value,
    episode_windows,
    fixed_length_tail,
    fixed_length_value,
)


def _latents(n: int, dim: int = 2) -> np.ndarray:
    """Frame index k has latent [k, 10k]: every window slot says which frame it holds."""
    return np.stack([np.arange(n), 10 * np.arange(n)], axis=1).astype(np.float32)[:, :dim]


def test_three_frame_windows_span_previous_current_next_and_pad_like_a_reset():
    w = episode_windows(_latents(5), n_frames=3, stride=1)
    assert w.z.shape == (4, 3, 2) and not w.absorbing.any()
    # window ending at frame j holds frames (j-2, j-1, j); frames before 0 repeat frame 0
    np.testing.assert_array_equal(w.z[:, :, 0], [[0, 0, 1], [0, 1, 2], [1, 2, 3], [2, 3, 4]])


def test_stride_spaces_the_frames():
    w = episode_windows(_latents(7), n_frames=3, stride=2)
    np.testing.assert_array_equal(w.z[:, :, 0], [[0, 0, 1], [0, 0, 2], [0, 1, 3], [0, 2, 4], [1, 3, 5], [2, 4, 6]])


def test_history_builds_the_same_windows_as_the_video_and_restarts_per_episode():
    for stride in (1, 2):
        a, b = _latents(6), _latents(4) + 100
        hist = WindowHistory(n_envs=1, n_frames=3, stride=stride)
        online = []
        for episode in (a, b):
            hist.start(0, episode[0])
            online += [hist.push(0, z) for z in episode[1:]]
        offline = Transitions.concat([episode_windows(a, 3, stride), episode_windows(b, 3, stride)])
        np.testing.assert_array_equal(np.stack(online), offline.z)  # never a frame of episode a after b starts


def test_absorbing_tail_after_a_termination():
    recent = _latents(5)[-3:]  # frames 2, 3, 4; frame 4 is terminal
    tail = absorbing_tail(recent, n_frames=3, stride=1)
    np.testing.assert_array_equal(tail.absorbing, [[False, False, True], [False, True, True], [True, True, True]])
    assert tail.z[0, 0, 0] == 3 and tail.z[0, 1, 0] == 4 and tail.z[1, 0, 0] == 4
    assert (tail.z[tail.absorbing] == 0).all()
    tail2 = absorbing_tail(_latents(6)[-5:], n_frames=3, stride=2)  # m = 4 mixed windows + A->A
    assert len(tail2) == 5 and tail2.absorbing[-1].all() and not tail2.absorbing[:, 0][:2].any()
    np.testing.assert_array_equal(tail2.z[0, :2, 0], [2, 4])  # T = 5: window ending at T+1 holds T-3, T-1, A
    short = absorbing_tail(_latents(1), n_frames=3, stride=1)  # a one-frame episode repeats z_0
    assert short.z[0, 0, 0] == 0 and short.z[0, 1, 0] == 0


def test_absorbing_value_is_the_discounted_infinite_tail():
    gamma, rewards = 0.9, np.array([1.0, -2.0, 0.5])  # two mixed windows, then A -> A for ever
    brute = gamma * 1.0 + gamma**2 * -2.0 + sum(gamma**j * 0.5 for j in range(3, 2000))
    assert absorbing_value(rewards, gamma) == pytest.approx(brute, rel=1e-9)
    with pytest.raises(ValueError, match="gamma"):
        absorbing_value(rewards, 1.0)


def test_fixed_length_tail_pads_a_crash_to_the_time_limit():
    time_limit, crash_step = 10, 4  # crashed after 4 of 10 steps: 6 steps left in the absorbing state
    recent = _latents(5)[-3:]  # frames 2, 3, 4; frame 4 is terminal
    tail = fixed_length_tail(recent, time_limit - crash_step, n_frames=3, stride=1)
    assert len(tail) == time_limit - crash_step == 6
    # the two mixed windows of the DAC tail, then A -> A for the remaining 4 steps
    dac = absorbing_tail(recent, n_frames=3, stride=1)
    np.testing.assert_array_equal(tail.absorbing[:2], dac.absorbing[:2])
    np.testing.assert_array_equal(tail.z[:2], dac.z[:2])
    assert tail.absorbing[2:].all()
    assert len(fixed_length_tail(recent, 1)) == 1 and not fixed_length_tail(recent, 1).absorbing[0, :2].any()
    assert len(fixed_length_tail(recent, 0)) == 0  # crashed on the last step: nothing left to pay
    with pytest.raises(ValueError, match="remaining_steps"):
        fixed_length_tail(recent, -1)


def test_fixed_length_value_is_the_discounted_sum_over_the_remaining_steps():
    gamma = 0.9
    rewards = np.array([1.0, -2.0, 0.5, 0.5, 0.5])  # two mixed windows, then A -> A for 3 steps
    hand = 0.9 * 1.0 + 0.81 * -2.0 + 0.729 * 0.5 + 0.6561 * 0.5 + 0.59049 * 0.5
    assert fixed_length_value(rewards, gamma) == pytest.approx(hand, rel=1e-12)
    assert fixed_length_value(rewards, 1.0) == pytest.approx(0.5, rel=1e-12)  # finite: gamma 1 is fine
    assert fixed_length_value(np.zeros(0), gamma) == 0.0
    # numbers seen on the road: logit -1.5 per absorbing step, crash at step 18 of 200 at gamma 0.99
    fixed = fixed_length_value(np.full(200 - 18, -1.5), 0.99)
    assert fixed == pytest.approx(-1.5 * 0.99 * (1 - 0.99**182) / 0.01, rel=1e-9)
    assert absorbing_value(np.full(3, -1.5), 0.99) < fixed < 0  # a finite tail costs less than DAC's


def test_absorbing_mode_is_validated_and_fixed_length_allows_gamma_one():
    with pytest.raises(ValueError, match="absorbing_mode"):
        GaifoConfig().apply({"absorbing_mode": "forever"})
    assert GaifoConfig().apply({"absorbing_mode": "fixed_length", "gamma": "1.0"}).gamma == 1.0
    with pytest.raises(ValueError, match="gamma"):
        GaifoConfig().apply({"absorbing_mode": "dac", "gamma": "1.0"})


def test_bad_shapes_fail_clearly():
    with pytest.raises(ValueError, match="at least two frames"):
        episode_windows(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="n_frames"):
        episode_windows(np.zeros((4, 3)), n_frames=1)
    with pytest.raises(ValueError, match="absorbing"):
        Transitions(np.zeros((2, 3, 4)), np.zeros((2, 2)))
