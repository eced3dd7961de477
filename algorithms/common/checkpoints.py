"""Checkpoints that let an interrupted SB3 run resume where it stopped.

Every ``every_steps`` env steps :class:`ResumableCheckpointCallback` writes, in this order::

    <prefix>_<steps>_steps.replay_buffer.pkl   (off-policy learners, when enabled)
    <prefix>_<steps>_steps.extra.pt            (RNG states of python/numpy/torch, step count, extra_state())
    <prefix>_<steps>_steps.zip                 (the SB3 model; written last, so a zip means a full set)

each through a temporary name and ``os.replace`` (atomic). ``latest_checkpoint(dir)`` finds the newest
complete set; ``load_checkpoint`` loads it and restores the RNG states. The episode in progress when the
run stopped is not restored: the resumed run starts a fresh episode (SB3 resets the env on ``learn``).
The naming follows SB3's ``CheckpointCallback``; this class adds the extra state and atomic writes.
"""

from __future__ import annotations

import dataclasses
import os
import random
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from algorithms.common.logging_callbacks import EpisodeTermsCallback, TqdmCallback, configure_logger

__all__ = [
    "Checkpoint",
    "ResumableCheckpointCallback",
    "latest_checkpoint",
    "load_checkpoint",
    "rng_state",
    "restore_rng_state",
    "EpisodeTermsCallback",
    "TqdmCallback",
    "configure_logger",
]

_ZIP = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps\.zip$")


@dataclasses.dataclass(frozen=True)
class Checkpoint:
    """One complete checkpoint on disk."""

    model_path: Path
    extra_path: Path | None
    replay_buffer_path: Path | None
    steps: int


def rng_state() -> dict[str, Any]:
    """The global RNG states SB3 and torch draw from (python, numpy, torch CPU, torch CUDA)."""
    state = {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["torch_cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng_state(state: dict[str, Any]) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    if "torch_cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["torch_cuda"])


class ResumableCheckpointCallback(BaseCallback):
    """Save model (+ replay buffer) (+ RNG and ``extra_state()``) every ``every_steps`` env steps.

    save_dir: checkpoint folder. extra_state: called at save time; its dict (tensors, numbers, arrays)
    goes into the ``.extra.pt`` file under ``"extra"`` (GAIfO: its discriminator and optimiser).
    keep_last: older complete sets beyond this many are deleted (replay buffers are large).
    Saving is keyed on ``model.num_timesteps``, so the schedule continues across a resume.
    """

    def __init__(
        self,
        save_dir: str | os.PathLike,
        every_steps: int,
        name_prefix: str = "model",
        save_replay_buffer: bool = True,
        extra_state: Callable[[], dict[str, Any]] | None = None,
        keep_last: int = 2,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        if every_steps < 1:
            raise ValueError(f"checkpoint every_steps must be >= 1, got {every_steps}")
        self.save_dir = Path(save_dir)
        self.every_steps = int(every_steps)
        self.name_prefix = name_prefix
        self.save_replay_buffer = save_replay_buffer
        self.extra_state = extra_state
        self.keep_last = keep_last
        self._last_saved_step = -1

    def _init_callback(self) -> None:
        self.save_dir.mkdir(parents=True, exist_ok=True)
        # a resumed run continues the schedule rather than saving again at once
        self._last_saved_step = self.model.num_timesteps - self.model.num_timesteps % self.every_steps

    def _due(self) -> bool:
        return self.model.num_timesteps - self._last_saved_step >= self.every_steps

    def _on_step(self) -> bool:
        return True

    # SB3 calls on_step before it stores the step's transition, so saving there would lose one transition.
    # Off-policy: save at rollout end (transition stored, before the gradient step). On-policy: save at
    # rollout start (right after the update), so the weights match the step count.
    def _on_rollout_end(self) -> None:
        if isinstance(self.model, OffPolicyAlgorithm) and self._due():
            self.save_now()

    def _on_rollout_start(self) -> None:
        if not isinstance(self.model, OffPolicyAlgorithm) and self._due():
            self.save_now()

    def save_now(self, model: Any | None = None) -> Checkpoint:
        """Write a checkpoint of ``model`` (default: the training model) at its current step count."""
        model = model or self.model
        steps = int(model.num_timesteps)
        base = self.save_dir / f"{self.name_prefix}_{steps}_steps"
        rb_path = None
        if self.save_replay_buffer and getattr(model, "replay_buffer", None) is not None:
            rb_path = base.with_name(base.name + ".replay_buffer.pkl")
            tmp = rb_path.with_name(rb_path.name + ".tmp.pkl")
            model.save_replay_buffer(tmp)
            os.replace(tmp, rb_path)
        extra_path = base.with_name(base.name + ".extra.pt")
        payload = {"steps": steps, "rng": rng_state(), "extra": self.extra_state() if self.extra_state else None}
        tmp = extra_path.with_name(extra_path.name + ".tmp")
        torch.save(payload, tmp)
        os.replace(tmp, extra_path)
        model_path = base.with_name(base.name + ".zip")
        tmp = base.with_name(base.name + ".tmp.zip")
        model.save(tmp)
        os.replace(tmp, model_path)
        self._last_saved_step = steps
        self._prune()
        if self.verbose:
            print(f"checkpoint: {model_path}")
        return Checkpoint(model_path, extra_path, rb_path, steps)

    def _prune(self) -> None:
        found = _checkpoints(self.save_dir, self.name_prefix)
        for old in found[: max(0, len(found) - self.keep_last)]:
            for path in (old.model_path, old.extra_path, old.replay_buffer_path):
                if path is not None:
                    path.unlink(missing_ok=True)


def _checkpoints(directory: Path, name_prefix: str | None) -> list[Checkpoint]:
    out = []
    for path in directory.glob("*_steps.zip"):
        match = _ZIP.match(path.name)
        if not match or (name_prefix is not None and match["prefix"] != name_prefix):
            continue
        stem = path.name[: -len(".zip")]
        extra = path.with_name(stem + ".extra.pt")
        rb = path.with_name(stem + ".replay_buffer.pkl")
        out.append(Checkpoint(path, extra if extra.exists() else None, rb if rb.exists() else None, int(match["steps"])))
    return sorted(out, key=lambda c: c.steps)


def latest_checkpoint(directory: str | os.PathLike, name_prefix: str | None = None) -> Checkpoint | None:
    """The newest complete checkpoint in ``directory`` (None when there is none or no folder)."""
    directory = Path(directory)
    if not directory.is_dir():
        return None
    found = _checkpoints(directory, name_prefix)
    return found[-1] if found else None


def load_checkpoint(
    checkpoint: Checkpoint, algo_cls: type, env: Any, device: str = "auto", restore_rng: bool = True
) -> tuple[Any, dict[str, Any] | None]:
    """(model, extra) from ``checkpoint``: SB3 ``algo_cls.load`` on ``env``, its replay buffer, RNG states.

    ``extra`` is whatever ``extra_state()`` returned at save time (None when not set). Continue with
    ``model.learn(total_steps - model.num_timesteps, reset_num_timesteps=False)``.
    """
    model = algo_cls.load(checkpoint.model_path, env=env, device=device)
    if checkpoint.replay_buffer_path is not None and hasattr(model, "load_replay_buffer"):
        model.load_replay_buffer(checkpoint.replay_buffer_path)
    extra = None
    if checkpoint.extra_path is not None:
        payload = torch.load(checkpoint.extra_path, map_location="cpu", weights_only=False)
        if restore_rng:
            restore_rng_state(payload["rng"])
        extra = payload.get("extra")
    return model, extra
