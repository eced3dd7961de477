"""Synthetic textured frames for reward tests: a long cv2-drawn strip seen through a sliding window."""

from __future__ import annotations

import cv2
import numpy as np


def textured_strip(seed: int, height_px: int = 96, width_px: int = 1200) -> np.ndarray:
    """uint8 [H, W, 3]: random filled shapes and text, non-repeating so every crop is distinct."""
    rng = np.random.default_rng(seed)
    img = np.full((height_px, width_px, 3), 128, np.uint8)
    for _ in range(width_px // 3):
        colour = tuple(int(c) for c in rng.integers(0, 256, 3))
        x, y = int(rng.integers(0, width_px)), int(rng.integers(0, height_px))
        kind = rng.integers(0, 3)
        if kind == 0:
            cv2.circle(img, (x, y), int(rng.integers(3, 14)), colour, -1)
        elif kind == 1:
            w, h = int(rng.integers(4, 24)), int(rng.integers(4, 24))
            cv2.rectangle(img, (x, y), (x + w, y + h), colour, -1)
        else:
            text = "".join(chr(int(c)) for c in rng.integers(65, 91, 2))
            cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, float(rng.uniform(0.4, 0.9)), colour, 2)
    return img


def sliding_frames(strip: np.ndarray, n_frames: int, step_px: int, size_px: int = 64, start_px: int = 0):
    """uint8 [N, S, S, 3]: square crops of ``strip`` moving right by ``step_px`` per frame (a 'drive')."""
    height = strip.shape[0]
    frames = []
    for i in range(n_frames):
        x = start_px + i * step_px
        crop = strip[:, x : x + height]
        frames.append(cv2.resize(crop, (size_px, size_px), interpolation=cv2.INTER_AREA))
    return np.stack(frames)


def sift_config(**overrides):
    """A SIFT reward config at the synthetic frames' 96 px (fast, deterministic)."""
    from algorithms.voila.reward import VoilaRewardConfig

    return VoilaRewardConfig(detector="sift", resolution_px=96, **overrides)
