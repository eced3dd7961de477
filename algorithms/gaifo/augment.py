"""Augmented discriminator inputs: the frames behind D's windows, shifted (and optionally jittered) before
the frozen encoder, a fresh draw for every D minibatch (DrQ, Kostrikov et al. 2020; PatchAIL pads by 4 px).

A single demonstration gives D about a hundred windows, which a 153-dimensional MLP separates from every
agent window within two rounds. Shifting the frames by up to ``gaifo.disc_shift_px`` pixels (edge
padding: the border row or column is repeated) moves each window's latents by a random amount that says
nothing about the behaviour, so D can no longer key on exact latents; the motion inside a window is kept,
because every frame of one window gets the same shift (and the same jitter). The policy's inputs, and the
rewards the policy is paid (D on the unaugmented latents), are never augmented.

Why frames are kept, not re-rendered: at the policy's resolution a frame is 12 KB (64 px), so a PPO
rollout's windows (4 x 512 steps x 3 frames) hold 75 MB and a 4000-step replay buffer 150 MB; a re-render
needs the env's exact state per step (the road's parked cars, a hand-held camera's time), which the
learner does not have, and costs more than the encoder does.

:func:`shift_vs_motion` measures the scale: how far a shift moves the latent, next to one control step of
the expert's own motion (``python -m benchmarks.gaifo_scale``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from algorithms.gaifo.transitions import Transitions, absorbing_tail, episode_windows, fixed_length_tail


@dataclasses.dataclass
class FrameWindows:
    """Windows of frames: frames uint8 [M, H, W, 3]; index int64 [B, n_frames] into frames (any valid
    index where the slot is absorbing: its latent is zeroed by D); absorbing bool [B, n_frames]."""

    frames: np.ndarray
    index: np.ndarray
    absorbing: np.ndarray

    def __post_init__(self) -> None:
        self.index = np.asarray(self.index, dtype=np.int64)
        self.absorbing = np.asarray(self.absorbing, dtype=bool)
        if self.frames.ndim != 4 or self.frames.dtype != np.uint8:
            raise ValueError(f"FrameWindows: frames must be uint8 [M, H, W, 3], got {self.frames.dtype} "
                             f"{self.frames.shape}")
        if self.index.ndim != 2 or self.index.shape != self.absorbing.shape:
            raise ValueError(f"FrameWindows: index and absorbing must be [B, n_frames], got {self.index.shape} "
                             f"and {self.absorbing.shape}")

    def __len__(self) -> int:
        return len(self.index)

    @property
    def n_frames(self) -> int:
        return self.index.shape[1]

    def rows(self, rows: np.ndarray) -> FrameWindows:
        return FrameWindows(self.frames, self.index[rows], self.absorbing[rows])

    @staticmethod
    def of_windows(window_frames: np.ndarray) -> FrameWindows:
        """Window frames uint8 [B, n_frames, H, W, 3] (each window's own frames, no absorbing slot)."""
        b, n = window_frames.shape[:2]
        return FrameWindows(window_frames.reshape(b * n, *window_frames.shape[2:]),
                            np.arange(b * n).reshape(b, n), np.zeros((b, n), dtype=bool))

    @staticmethod
    def concat(parts: list[FrameWindows]) -> FrameWindows:
        """One FrameWindows from several, each part's indices offset into the joined frames."""
        offsets = np.cumsum([0, *[len(p.frames) for p in parts[:-1]]])
        return FrameWindows(np.concatenate([p.frames for p in parts]),
                            np.concatenate([p.index + o for p, o in zip(parts, offsets, strict=True)]),
                            np.concatenate([p.absorbing for p in parts]))


def _index_windows(t: Transitions) -> tuple[np.ndarray, np.ndarray]:
    """Windows built on frame numbers (latents of width 1 that hold the index) -> (index, absorbing)."""
    return np.rint(t.z[:, :, 0]).astype(np.int64), t.absorbing


def episode_frame_windows(frames: np.ndarray, n_frames: int = 3, stride: int = 1) -> FrameWindows:
    """Every window of one episode / video as :func:`episode_windows` builds them, on its frames."""
    frames = np.asarray(frames)
    index, absorbing = _index_windows(episode_windows(np.arange(len(frames), dtype=np.float32)[:, None],
                                                      n_frames, stride))
    return FrameWindows(frames, index, absorbing)


def tail_frame_windows(recent_frames: np.ndarray, remaining_steps: int | None, n_frames: int = 3,
                       stride: int = 1) -> FrameWindows:
    """The absorbing tail of a termination on its frames: :func:`fixed_length_tail` (``remaining_steps``
    windows) or, with ``remaining_steps=None``, DAC's :func:`absorbing_tail` (one copy of each window).
    recent_frames uint8 [M, H, W, 3]: the episode's last frames, newest last."""
    numbers = np.arange(len(recent_frames), dtype=np.float32)[:, None]
    tail = (absorbing_tail(numbers, n_frames, stride) if remaining_steps is None
            else fixed_length_tail(numbers, remaining_steps, n_frames, stride))
    index, absorbing = _index_windows(tail)
    return FrameWindows(np.asarray(recent_frames), np.where(absorbing, 0, index), absorbing)


def shift_frames(frames: np.ndarray, dy: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """frames uint8 [B, H, W, 3] moved by (dy[b], dx[b]) pixels with edge padding (the border repeats).

    Output pixel (i, j) of frame b is input pixel (clip(i + dy[b]), clip(j + dx[b])): the picture moves by
    (-dy, -dx), as a crop at offset (pad + dy, pad + dx) of an edge-padded frame does (DrQ's random shift).
    """
    b, h, w = frames.shape[:3]
    rows = np.clip(np.arange(h)[None, :] + np.asarray(dy)[:, None], 0, h - 1)  # [B, H]
    cols = np.clip(np.arange(w)[None, :] + np.asarray(dx)[:, None], 0, w - 1)  # [B, W]
    return frames[np.arange(b)[:, None, None], rows[:, :, None], cols[:, None, :]]


@dataclasses.dataclass(frozen=True)
class Augmenter:
    """Random shift of up to ``shift_px`` pixels (edge padding) and, optionally, brightness (an offset of up
    to +-``brightness`` of the 0..255 range) and contrast (a gain in 1 +- ``contrast`` about the frame's mean),
    one draw per window, the same for every frame of the window; frames stay uint8 in 0..255."""

    shift_px: int = 4
    brightness: float = 0.0
    contrast: float = 0.0

    @property
    def active(self) -> bool:
        return self.shift_px > 0 or self.brightness > 0 or self.contrast > 0

    @staticmethod
    def of(config: Any) -> Augmenter:
        """From a GaifoConfig (``disc_shift_px``, ``disc_brightness``, ``disc_contrast``)."""
        return Augmenter(int(config.disc_shift_px), float(config.disc_brightness), float(config.disc_contrast))

    def window_frames(self, windows: FrameWindows, rng: np.random.Generator) -> np.ndarray:
        """Augmented frames of every window: uint8 [B, n_frames, H, W, 3] (a fresh draw per call)."""
        b, n = windows.index.shape
        frames = windows.frames[windows.index.reshape(-1)]  # [B * n, H, W, 3]
        if self.shift_px > 0:
            dy, dx = (np.repeat(rng.integers(-self.shift_px, self.shift_px + 1, size=b), n) for _ in range(2))
            frames = shift_frames(frames, dy, dx)
        if self.brightness > 0 or self.contrast > 0:
            gain = np.repeat(1.0 + rng.uniform(-self.contrast, self.contrast, size=b), n)[:, None, None, None]
            offset = np.repeat(255.0 * rng.uniform(-self.brightness, self.brightness, size=b), n)[:, None, None, None]
            x = frames.astype(np.float32)
            mean = x.mean(axis=(1, 2, 3), keepdims=True)
            frames = np.clip(np.rint((x - mean) * gain + mean + offset), 0, 255).astype(np.uint8)
        return frames.reshape(b, n, *frames.shape[1:])

    def encode(self, encoder: Any, windows: FrameWindows, rng: np.random.Generator) -> Transitions:
        """Augmented windows through the frozen encoder: Transitions z float32 [B, n_frames, L]."""
        frames = self.window_frames(windows, rng)
        b, n = frames.shape[:2]
        z = encoder.encode(frames.reshape(b * n, *frames.shape[2:])).reshape(b, n, -1)
        return Transitions(np.where(windows.absorbing[:, :, None], 0.0, z), windows.absorbing)


def shift_vs_motion(encoder: Any, frames: np.ndarray, shift_px: int = 4, seed: int = 0) -> dict[str, float]:
    """How far a random shift of up to ``shift_px`` moves the latent, next to one control step of motion.

    frames uint8 [N, H, W, 3]: consecutive frames of one episode (one per control step). Returns the mean
    Euclidean latent distance of each frame to its shifted copy (a fresh shift in -s..s per frame, both axes),
    to its own maximal (s, s) shift, and to the next frame, plus the latents' per-dimension std (the scale D
    standardises by) and the ratios shift / step.
    """
    frames = np.asarray(frames)
    rng = np.random.default_rng(seed)
    z = encoder.encode(frames)
    n = len(frames)
    dy, dx = rng.integers(-shift_px, shift_px + 1, size=n), rng.integers(-shift_px, shift_px + 1, size=n)
    random_shift = np.linalg.norm(encoder.encode(shift_frames(frames, dy, dx)) - z, axis=1)
    full = np.full(n, shift_px)
    max_shift = np.linalg.norm(encoder.encode(shift_frames(frames, full, full)) - z, axis=1)
    step = np.linalg.norm(np.diff(z, axis=0), axis=1)
    return {"shift_px": float(shift_px), "frames": float(n),
            "random_shift_latent_dist": float(random_shift.mean()),
            "max_shift_latent_dist": float(max_shift.mean()),
            "step_latent_dist": float(step.mean()),
            "random_shift_over_step": float(random_shift.mean() / max(step.mean(), 1e-12)),
            "max_shift_over_step": float(max_shift.mean() / max(step.mean(), 1e-12)),
            "latent_std_mean": float(z.std(axis=0).mean())}
