"""Run logging for SB3 learners: CSV + TensorBoard that append on resume, per-episode reward terms, tqdm.

- ``configure_logger(out_dir)``: an SB3 Logger writing ``progress.csv`` (appending, unlike SB3's own CSV
  writer which truncates) and TensorBoard events under ``tb/``.
- ``EpisodeTermsCallback``: one row per finished episode in ``episodes.csv`` (step, env index, world,
  return, length, collided, and the episode mean / last value of every ``info["reward_terms"]`` entry:
  VOILA's F, V, matches, retrieval_index; GAIfO's discriminator terms), and the same numbers recorded
  to the SB3 logger (so they reach TensorBoard) under ``episode/``.
- ``TqdmCallback``: a tqdm progress bar over env steps (SB3's own needs ``rich``), resuming at the
  model's step count.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat, Logger, TensorBoardOutputFormat
from tqdm.auto import tqdm


class AppendingCSVOutputFormat(CSVOutputFormat):
    """SB3's CSV writer, but an existing file is continued (its header kept) instead of truncated."""

    def __init__(self, filename: str | os.PathLike):
        path = Path(filename)
        if path.exists() and path.stat().st_size > 0:
            self.file = open(path, "r+")  # noqa: SIM115  (closed by close())
            header = self.file.readline().rstrip("\n")
            self.keys = [k for k in header.split(",") if k]
            self.file.seek(0, os.SEEK_END)
            self.separator = ","
            self.quotechar = '"'
        else:
            super().__init__(str(path))


def configure_logger(out_dir: str | os.PathLike, tensorboard: bool = True) -> Logger:
    """SB3 Logger -> ``out_dir/progress.csv`` (appending) and ``out_dir/tb/`` (TensorBoard)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    formats: list[Any] = [AppendingCSVOutputFormat(out_dir / "progress.csv")]
    if tensorboard:
        formats.append(TensorBoardOutputFormat(str(out_dir / "tb")))
    return Logger(str(out_dir), formats)


class EpisodeTermsCallback(BaseCallback):
    """Per-episode rows in ``csv_path`` + ``episode/*`` records in the SB3 logger.

    When an imitation reward replaced the env's (``info["env_reward"]``, ImitationRewardWrapper), each
    episode is also logged as ``returns/imitation_return`` (what the learner optimises) and
    ``returns/env_return`` (the world's progress reward, never seen by the learner): the names every
    learner logs, so curves of VOILA, its controls and GAIfO mean the same thing. (GAIfO relabels its
    rewards after the rollout, so its round callback logs both itself.)

    world_names: optional per-env-index callable/list giving the world of that env's current episode
    (e.g. from a world-switching env); otherwise ``info["world_id"]`` when present.

    learner_return: False when the rewards seen at step time are not the learner's (GAIfO's discriminator
    rewrites them after the step): the ``return`` column is then left empty rather than filled with the env's
    reward under the learner's name; ``env_return`` is written either way.
    """

    BASE = ("step", "env", "world_id", "return", "env_return", "length", "collided")

    def __init__(self, csv_path: str | os.PathLike, verbose: int = 0, learner_return: bool = True):
        super().__init__(verbose)
        self.csv_path = Path(csv_path)
        self.learner_return = learner_return
        self._file = None
        self._writer: csv.DictWriter | None = None
        self._acc: list[dict[str, Any]] = []

    def _init_callback(self) -> None:
        self._acc = [self._fresh() for _ in range(self.training_env.num_envs)]

    @staticmethod
    def _fresh() -> dict[str, Any]:
        return {"return": 0.0, "env_return": 0.0, "replaced": False, "length": 0, "collided": False, "terms": {},
                "last": {}, "world_id": ""}

    def _open(self, term_keys: list[str]) -> None:
        self.csv_path.parent.mkdir(parents=True, exist_ok=True)
        fields = list(self.BASE) + [f"{k}_mean" for k in term_keys] + [f"{k}_last" for k in term_keys]
        if self.csv_path.exists() and self.csv_path.stat().st_size > 0:
            with open(self.csv_path) as f:
                fields = next(csv.reader(f))  # resume: keep the file's columns
            self._file = open(self.csv_path, "a", newline="")  # noqa: SIM115
            self._writer = csv.DictWriter(self._file, fields, extrasaction="ignore")
        else:
            self._file = open(self.csv_path, "w", newline="")  # noqa: SIM115
            self._writer = csv.DictWriter(self._file, fields, extrasaction="ignore")
            self._writer.writeheader()

    def _on_step(self) -> bool:
        infos = self.locals.get("infos", [])
        rewards = np.asarray(self.locals.get("rewards", np.zeros(len(infos))), dtype=np.float64).reshape(-1)
        dones = np.asarray(self.locals.get("dones", np.zeros(len(infos), bool))).reshape(-1)
        for i, info in enumerate(infos):
            acc = self._acc[i]
            acc["return"] += float(rewards[i])
            acc["env_return"] += float(info.get("env_reward", rewards[i]))
            acc["replaced"] |= "env_reward" in info
            acc["length"] += 1
            acc["collided"] |= bool(info.get("collision", False))
            acc["world_id"] = info.get("world_id", acc["world_id"])
            for key, value in info.get("reward_terms", {}).items():
                acc["terms"].setdefault(key, []).append(float(value))
                acc["last"][key] = float(value)
            if dones[i]:
                self._finish(i, acc)
                self._acc[i] = self._fresh()
        return True

    def _finish(self, env_index: int, acc: dict[str, Any]) -> None:
        row: dict[str, Any] = {
            "step": self.num_timesteps,
            "env": env_index,
            "world_id": acc["world_id"],
            "return": acc["return"] if self.learner_return else "",
            "env_return": acc["env_return"],
            "length": acc["length"],
            "collided": int(acc["collided"]),
        }
        for key, values in acc["terms"].items():
            row[f"{key}_mean"] = float(np.mean(values))
            row[f"{key}_last"] = acc["last"][key]
        if self._writer is None:
            self._open(sorted(acc["terms"]))
        self._writer.writerow(row)
        self._file.flush()
        for key in ("return", "length", "collided") if self.learner_return else ("length", "collided"):
            self.logger.record_mean(f"episode/{key}", float(row[key]))
        if acc["replaced"]:
            self.logger.record_mean("returns/imitation_return", acc["return"])
            self.logger.record_mean("returns/env_return", acc["env_return"])
        for key in acc["terms"]:
            self.logger.record_mean(f"episode/{key}_mean", row[f"{key}_mean"])

    def _on_training_end(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file, self._writer = None, None


class TqdmCallback(BaseCallback):
    """tqdm bar over env steps up to ``total_steps``, starting at the model's current step count."""

    def __init__(self, total_steps: int, desc: str = "train", disable: bool = False):
        super().__init__()
        self.total_steps = total_steps
        self.desc = desc
        self.disable = disable
        self._bar = None

    def _on_training_start(self) -> None:
        self._bar = tqdm(total=self.total_steps, initial=self.model.num_timesteps, desc=self.desc,
                         disable=self.disable, dynamic_ncols=True)

    def _on_step(self) -> bool:
        if self._bar is not None:
            self._bar.update(self.model.num_timesteps - self._bar.n)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
