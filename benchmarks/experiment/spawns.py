"""Where evaluation episodes start: the spawn seeds of every (training seed, world)."""

from __future__ import annotations

import zlib

import numpy as np

COMMON_SPAWNS_ENTROPY = 0x5EED_E7A1
"""Entropy of the ``eval.spawns="common"`` list: a constant, so the list is a function of the world only
(and differs from every training seed's ``per-seed`` list)."""


def eval_seeds(seed: int, world_id: str, n_episodes: int, spawns: str = "per-seed") -> list[int]:
    """Episode seeds (spawns) for one world, ``n_episodes`` of them.

    ``per-seed``: a function of (training seed, world), so every algorithm with the same training seed is
    evaluated from the same spawns. ``common``: a function of the world only, so every cell of a suite meets
    the same episodes whatever its seed (``seed`` is ignored)."""
    if spawns not in ("common", "per-seed"):
        raise ValueError(f"eval spawns {spawns!r} unknown; use 'common' or 'per-seed'")
    head = COMMON_SPAWNS_ENTROPY if spawns == "common" else seed
    seq = np.random.SeedSequence([head, zlib.crc32(world_id.encode())])
    return [int(s) for s in seq.generate_state(n_episodes, dtype=np.uint32)]
