"""What the harness needs to know about worlds, behind one small interface.

The parent process asks a :class:`WorldProvider` for splits, rigs, expert trajectories and demonstration
videos *before* any cell starts, and hands the answers to the cells as plain data; cells never call it.
:class:`EnvsProvider` answers from ``envs.registry`` and ``envs.demos`` (the product); tests may pass a
stand-in provider in a suite of their own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

CONDITIONS = ("matched", "mismatched", "none")
"""``matched``: the demonstration comes from the imitator's own rig; ``mismatched``: from the world's
demonstrator rig; ``none``: references that use no demonstration (expert, suboptimal, random)."""


class WorldProvider(Protocol):
    def check(self, world_id: str) -> None:
        """Raise ``KeyError``/``ValueError`` with a one-line message if ``world_id`` is unknown."""

    def split(self, world_id: str) -> str:
        """``train``, ``heldout`` or ``deploy``."""

    def imitator_rig(self, world_id: str) -> str: ...

    def demonstrator_rig(self, world_id: str) -> str: ...

    def expert_xy(self, world_id: str, seed: int) -> np.ndarray:
        """The expert's path on ``world_id``: float64 [N, 2] (x_m, y_m); the Hausdorff reference."""

    def demo_path(self, world_id: str, rig: str, resolution_px: int, seed: int, frames_per_step: int = 1,
                  run_up_m: float = 0.0, lossless: bool = False) -> Path:
        """A cached demonstration video of ``world_id`` recorded from ``rig`` (``frames_per_step`` frames
        per control step; lossless: bit-exact frames)."""


def demo_rig(provider: WorldProvider, world_id: str, condition: str):
    """The rig a condition's demonstration is recorded from (None for ``none``): a rig name, or a Rig for
    a condition the provider defines itself (``provider.condition_rig(world_id, condition)``, e.g. the
    height sweep's ``height-2.0m``; None there means "not mine")."""
    if condition == "matched":
        return provider.imitator_rig(world_id)
    if condition == "mismatched":
        return provider.demonstrator_rig(world_id)
    if condition == "none":
        return None
    own = getattr(provider, "condition_rig", None)
    rig = own(world_id, condition) if own is not None else None
    if rig is not None:
        return rig
    raise ValueError(f"unknown condition {condition!r}; use one of {CONDITIONS}")


class EnvsProvider:
    """Worlds from ``envs`` (importing it registers every gymnasium id)."""

    def _registry(self):
        import envs  # noqa: F401  (registers the worlds)
        from envs import registry

        return registry

    def check(self, world_id: str) -> None:
        self._registry().get_world(world_id)

    def split(self, world_id: str) -> str:
        return self._registry().get_world(world_id).split

    def domain(self, world_id: str) -> str:
        """``road`` or ``hallway``: a suite evaluates only worlds of its own domain."""
        return self._registry().get_world(world_id).domain

    def imitator_rig(self, world_id: str) -> str:
        return self._registry().get_world(world_id).imitator_rig

    def demonstrator_rig(self, world_id: str) -> str:
        return self._registry().get_world(world_id).demonstrator_rig

    def expert_xy(self, world_id: str, seed: int) -> np.ndarray:
        from envs.demos import expert_trajectory

        return np.asarray(expert_trajectory(world_id, seed=seed), dtype=np.float64)

    def demo_path(self, world_id: str, rig: str, resolution_px: int, seed: int, frames_per_step: int = 1,
                  run_up_m: float = 0.0, lossless: bool = False) -> Path:
        from envs.demos import cached_demo

        return Path(cached_demo(world_id, rig, resolution=resolution_px, seed=seed,
                                frames_per_step=frames_per_step, run_up_m=run_up_m, lossless=lossless))
