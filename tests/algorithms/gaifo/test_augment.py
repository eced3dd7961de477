"""Augmented discriminator inputs: a fresh shift (and jitter) per draw that keeps shape and range and moves
every frame of a window alike; frame windows that line up with the latent windows (tails included); a D
that augments needs the frames behind both sides' windows.

No rendering, no RAE: frames are small random arrays and the "encoder" a fixed linear map of the pixels.
"""

import numpy as np
import pytest

from algorithms.gaifo.augment import (
    Augmenter,
    FrameWindows,
    episode_frame_windows,
    shift_frames,
    shift_vs_motion,
    tail_frame_windows,
)
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.discriminator import DiscriminatorTrainer
from algorithms.gaifo.train import expert_frame_windows, expert_transitions
from algorithms.gaifo.transitions import episode_windows, fixed_length_tail

PX, L = 16, 6


class LinearEncoder:
    """A fixed linear map of the frame's pixels to L values: shifts and jitter move its output."""

    resolution_px = PX
    latent_dim = L

    def __init__(self, seed: int = 0):
        self.w = np.random.default_rng(seed).normal(size=(PX * PX * 3, L)).astype(np.float32) / (PX * 8)

    def encode(self, frames: np.ndarray) -> np.ndarray:
        x = np.asarray(frames, dtype=np.float32).reshape(len(frames), -1) / 255.0
        return x @ self.w


def _frames(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, size=(n, PX, PX, 3), dtype=np.uint8)


def test_shift_is_an_edge_padded_crop():
    frames = _frames(3)
    out = shift_frames(frames, np.array([4, -2, 0]), np.array([-3, 0, 4]))
    for b, (dy, dx) in enumerate([(4, -3), (-2, 0), (0, 4)]):
        padded = np.pad(frames[b], ((4, 4), (4, 4), (0, 0)), mode="edge")
        assert np.array_equal(out[b], padded[4 + dy: 4 + dy + PX, 4 + dx: 4 + dx + PX])


@pytest.mark.parametrize("augmenter", [Augmenter(4), Augmenter(4, brightness=0.2, contrast=0.3)])
def test_augmented_batch_differs_between_draws_keeps_shape_range_and_moves_a_window_alike(augmenter):
    frames = _frames(20)
    windows = episode_frame_windows(frames, 3, 1)
    rng = np.random.default_rng(0)
    first, second = augmenter.window_frames(windows, rng), augmenter.window_frames(windows, rng)
    assert first.shape == second.shape == (len(windows), 3, PX, PX, 3)
    assert first.dtype == second.dtype == np.uint8
    assert not np.array_equal(first, second)
    if augmenter.brightness == 0 and augmenter.contrast == 0:  # a shift only moves pixels: same value range
        assert first.min() >= frames.min() and first.max() <= frames.max()
        # every frame of a window got the same shift: a constant picture moved alike stays alike
        still = FrameWindows(np.repeat(frames[:1], 3, axis=0), np.array([[0, 1, 2]] * 50), np.zeros((50, 3), bool))
        moved = augmenter.window_frames(still, rng)
        assert all(np.array_equal(w[0], w[1]) and np.array_equal(w[1], w[2]) for w in moved)
        assert len({w[0].tobytes() for w in moved}) > 1
    encoder = LinearEncoder()
    z1 = augmenter.encode(encoder, windows, rng).z
    z2 = augmenter.encode(encoder, windows, rng).z
    assert z1.shape == (len(windows), 3, L) and not np.allclose(z1, z2)


def test_frame_windows_line_up_with_latent_windows_and_tails():
    frames, encoder = _frames(12, seed=1), LinearEncoder()
    z = encoder.encode(frames)
    expert = expert_transitions([z], 3, 1, terminated=[True])
    frame_windows = expert_frame_windows([frames], 3, 1, terminated=[True])
    assert len(frame_windows) == len(expert)
    real = ~expert.absorbing
    assert np.array_equal(frame_windows.absorbing, expert.absorbing)
    assert np.allclose(encoder.encode(frame_windows.frames[frame_windows.index[real]]), expert.z[real], atol=1e-6)
    tail = fixed_length_tail(z[-3:], 5, 3, 1)
    tail_frames = tail_frame_windows(frames[-3:], 5, 3, 1)
    assert np.array_equal(tail.absorbing, tail_frames.absorbing)
    keep = ~tail.absorbing
    assert np.allclose(encoder.encode(tail_frames.frames[tail_frames.index[keep]]), tail.z[keep], atol=1e-6)
    assert np.array_equal(episode_windows(z).absorbing, episode_frame_windows(frames).absorbing)


def test_augmented_discriminator_needs_frames_and_trains_on_them():
    frames, encoder = _frames(30, seed=2), LinearEncoder()
    expert = expert_transitions([encoder.encode(frames)])
    cfg = GaifoConfig(disc_shift_px=4, disc_batch_size=16, disc_net_arch=(16,))
    with pytest.raises(ValueError, match="expert_frames"):
        DiscriminatorTrainer(L, expert, cfg, seed=0)
    disc = DiscriminatorTrainer(L, expert, cfg, seed=0, expert_frames=expert_frame_windows([frames]), encoder=encoder)
    agent_frames = _frames(30, seed=3)
    agent = expert_transitions([encoder.encode(agent_frames)])
    with pytest.raises(ValueError, match="agent_frames"):
        disc.update(agent, n_updates=1)
    stats = disc.update(agent, n_updates=3, agent_frames=expert_frame_windows([agent_frames]))
    assert np.isfinite(stats["loss"])


def test_shift_vs_motion_reports_both_scales():
    frames = np.repeat(np.linspace(0, 255, PX, dtype=np.uint8)[None, None, :, None], PX, axis=1)
    frames = np.repeat(np.repeat(frames, 3, axis=3), 5, axis=0).copy()
    frames[1:] = shift_frames(frames[1:], np.zeros(4, int), np.arange(1, 5))  # one pixel of motion per step
    out = shift_vs_motion(LinearEncoder(), frames, shift_px=4)
    assert out["step_latent_dist"] > 0 and out["max_shift_latent_dist"] > out["step_latent_dist"]
