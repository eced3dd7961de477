"""Controls for VOILA: what the same trainer learns when the reward carries no imitation.

Both train with VOILA's trainer (same SAC, policy input, seeds, budget), so a VOILA result that does
not beat them is explained by survival, not by the demonstration.

- ``survival``: a constant alive bonus and VOILA's done events (:mod:`algorithms.voila.survival`).
- ``voila-shuffled`` (here): VOILA on the demonstration's frames in a seeded random order
  (:func:`shuffled_frames`): the same pictures without their temporal structure.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np


# -- voila-shuffled -----------------------------------------------------------------------------------
def shuffled_frames(frames: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(frames[perm], perm) for a seeded permutation perm [N] of the demonstration frames [N, H, W, 3].

    For N >= 2 the permutation is never the identity (a draw that happens to be is rolled by one), so the
    control always loses the frame order it is meant to lose.
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or len(frames) == 0:
        raise ValueError(f"shuffled_frames: expected frames [N, H, W, 3] with N >= 1, got shape {frames.shape}")
    perm = np.random.default_rng(seed).permutation(len(frames))
    if len(perm) >= 2 and np.array_equal(perm, np.arange(len(perm))):
        perm = np.roll(perm, 1)
    return frames[perm], perm


def permutation_seed(cell_seed: int, world_id: str) -> int:
    """The shuffle's seed: a function of the cell's seed and the world only (recorded in the cell's meta)."""
    return int(np.random.SeedSequence([cell_seed, zlib.crc32(world_id.encode())]).generate_state(1)[0])


def train_voila_shuffled(config: Any, train_worlds: Sequence[str], demo_paths: Sequence[str | os.PathLike],
                         encoder: Any, out_dir: str | os.PathLike, seed: int, progress: bool = True) -> Any:
    """VOILA on each demonstration's frames in a seeded random order (seed from the cell seed and world)."""
    from algorithms.voila.train import train_voila
    from envs.demos import load_demo

    demos, shuffles = [], []
    for world_id, path in zip(train_worlds, demo_paths, strict=True):
        frames = np.asarray(load_demo(path, resolution=config.reward.resolution_px).frames)
        perm_seed = permutation_seed(seed, world_id)
        shuffled, perm = shuffled_frames(frames, perm_seed)
        demos.append(shuffled)
        shuffles.append({"world": world_id, "demo": str(path), "permutation_seed": perm_seed,
                         "permutation": perm.tolist()})
    return train_voila(config, list(train_worlds), demos, encoder, out_dir, seed=seed, progress=progress,
                       algorithm="voila-shuffled", meta_extra={"control": {"kind": "voila-shuffled",
                                                                           "shuffles": shuffles}})
