"""One training run's lifecycle for every learner: what stable-baselines3's ``BaseAlgorithm`` does around
``learn``, one level up (the run folder, resume, logs, meta), written once.

:meth:`Trainer.run` does, for VOILA, its controls and GAIfO alike:

1. validate the config; resolve its torch ``device`` (CUDA asked for but absent: one-line
   :class:`~core.config.ConfigError`); fix torch's thread count when asked; write ``config.json``;
2. seed python/numpy/torch, build the training VecEnv from the algorithm's env factories, each
   ``EpisodeStartRecorder(Monitor(env))`` (the exact resume of :mod:`algorithms.common.checkpoints`), seed it;
3. ``setup(venv)`` (the algorithm's own objects, e.g. GAIfO's discriminator), then ``build_model``;
4. resume: a finished run (``final/model.zip`` holding at least ``total_steps``) is reloaded and trains
   nothing; otherwise the newest checkpoint ``checkpoints/<prefix>_<steps>_steps.*`` is restored exactly
   and the log rows written after it are dropped;
5. ``learn`` with the SB3 logger (``logs/progress.csv``, appending, and ``logs/tb/``) and the callbacks:
   the algorithm's own first (they may rewrite the rollout), then checkpoints, per-episode terms
   (``logs/episodes.csv``, ``returns/env_return`` and ``returns/imitation_return``), a tqdm bar;
6. ``final/model.zip`` (after the algorithm's sidecar, so a zip means a complete pair), ``select`` the
   evaluated policy, ``selection.json``, ``meta.json`` (:data:`META_KEYS`).

An algorithm subclasses :class:`Trainer` and writes only what differs: ``checkpoint_prefix``,
``env_fns`` (where the reward comes from: VOILA's sits in a wrapper inside each env, GAIfO rewrites the
rollout buffer in a callback), ``build_model`` (its SB3 learner) and, when it has them, ``setup``,
``callbacks``, ``extra_state``/``load_extra_state`` (what its checkpoints carry beyond SB3's), the final
``sidecar``, ``select`` (how the evaluated checkpoint is chosen) and ``meta``.
:meth:`Trainer.train` wraps the result in a :class:`~algorithms.common.policy.TrainedPolicy` whose eval
env is the training env's observation pipeline without the reward (same ``max_episode_steps``).
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from algorithms.common.checkpoints import (
    EpisodeStartRecorder,
    EpisodeTermsCallback,
    ResumableCheckpointCallback,
    TqdmCallback,
    checkpoints_newest_first,
    configure_logger,
    drop_log_rows_after,
    load_checkpoint,
    load_weights,
    saved_steps,
)
from algorithms.common.ledger import WrittenFiles
from algorithms.common.policy import PolicyEnvs, TrainedPolicy, sb3_policy_fn
from core.atomic import atomic_path, write_json
from core.config import ConfigError

META_KEYS: dict[str, str] = {
    "algorithm": "what was trained, as the registry names it (voila, voila-lidar, survival, voila-shuffled, gaifo)",
    "seed": "the run's seed (python, numpy, torch, SB3, the envs)",
    "train_worlds": "gymnasium ids of the training worlds ([] for ready-made envs)",
    "demos": "one entry per demonstration: its path, or '<frames (N, H, W, 3)>' for frames given as an array",
    "rig": "the imitator's rig on the first training world (None for ready-made envs)",
    "encoder": "folder of the frozen RAE the policy reads (None for lidar policies and ready-made envs)",
    "total_steps": "env steps the returned model has taken (PPO rounds up to whole rollouts)",
    "resumed_from": "the checkpoint or final model this call started from (None: a fresh run)",
    "resumed_from_step": "env steps already taken when this call started (0: a fresh run)",
    "train_wall_s": "wall time of this call [s]: envs, model, resume, learn, selection",
    "steps_per_s": "env steps this call took per second of train_wall_s (None when it took none)",
    "device": "torch device of the SB3 learner",
    "torch_threads": "torch's intra-op thread count during the run",
    "selected": "which policy is returned and evaluated (final, best, ...; see selection.json)",
    "config": "the resolved config (also in config.json)",
    "out_dir": "the run folder",
}
"""The keys every trainer's ``meta.json`` (and ``TrainedPolicy.meta``) has; an algorithm adds its own
(GAIfO: ``best_by``, ``best_return``, ``best_step``, ...; the controls: ``control``)."""


def resolve_device(key: str, value: str) -> str:
    """The torch device ``value`` names (``cpu``, ``cuda``, ``cuda:N``, ``auto``), checked on this machine.

    Raises :class:`ConfigError` (one line naming ``key`` and the fix) when CUDA is asked for and torch
    sees no such device: SB3 would fall back to the CPU silently.
    """
    import torch

    if value == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if value.startswith("cuda"):
        index = int(value.partition(":")[2] or 0)
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if index >= count:
            raise ConfigError(f"{key}={value!r}: torch sees {count} CUDA device(s) here; use --set {key}=cpu")
    return value


def describe_demos(demos: Sequence[Any]) -> list[str]:
    """Demonstrations as meta records them: a path as text, frames [N, H, W, 3] by their shape."""
    return [f"<frames {tuple(d.shape)}>" if isinstance(d, np.ndarray) else str(d) for d in demos]


class Trainer:
    """The run lifecycle; subclasses plug in their learner, reward source and checkpoint selection.

    config: the algorithm's Config (needs ``total_steps``, ``checkpoint_every_steps``, ``device``).
    out_dir: the run folder; re-running on it resumes. worlds: how the policy sees its worlds (None for
    ready-made envs: then there is no eval env). demos: the demonstrations, for meta only.
    torch_threads: set torch's (process-wide) thread count before the run (None: leave it, e.g. as the cell set it).
    algorithm: the name in meta (default ``checkpoint_prefix``). meta_extra: more meta keys from the caller.
    """

    checkpoint_prefix = "model"
    """Checkpoint file prefix (``checkpoints/<prefix>_<steps>_steps.zip``); also the config's section name."""
    log_interval = 1
    """SB3's ``learn(log_interval=...)``: episodes (off-policy) or rollouts (on-policy) per progress.csv row."""

    def __init__(self, config: Any, out_dir: str | os.PathLike, seed: int, *, progress: bool = True,
                 worlds: PolicyEnvs | None = None, train_worlds: Sequence[str] = (),
                 demos: Sequence[Any] = (), torch_threads: int | None = None, algorithm: str | None = None,
                 meta_extra: dict[str, Any] | None = None):
        self.config = config
        self.out_dir = Path(out_dir)
        self.seed = int(seed)
        self.progress = progress
        self.worlds = worlds
        self.train_worlds = list(train_worlds)
        self.demos = list(demos)
        self.torch_threads = torch_threads
        self.algorithm = algorithm or self.checkpoint_prefix
        self.meta_extra = dict(meta_extra or {})

    # -- the plug-in points ------------------------------------------------------------------------
    def check_config(self) -> None:
        """Cross-field checks once every override is applied (fields are validated as they are set)."""
        self.config.validate()

    def env_fns(self) -> list[Callable[[], gymnasium.Env]]:
        """The training envs' factories, one per VecEnv slot (the reward is the algorithm's business)."""
        raise NotImplementedError

    def vec_env_class(self) -> type:
        from stable_baselines3.common.vec_env import DummyVecEnv

        return DummyVecEnv

    def setup(self, venv: Any) -> None:
        """Build what the algorithm needs besides the SB3 model, before it (e.g. GAIfO's discriminator)."""

    def build_model(self, venv: Any, device: str) -> Any:
        """The SB3 learner on ``venv``, built as a fresh run builds it (a resume fills its tensors in)."""
        raise NotImplementedError

    def callbacks(self, model: Any) -> list[Any]:
        """The algorithm's own callbacks; they run before the common ones (checkpoints, episode terms)."""
        return []

    @property
    def rewards_relabelled(self) -> bool:
        """True when the learner's rewards are written after the env step (a discriminator's), so the
        step-time reward is the env's and the episode log must not call it the learner's return."""
        return False

    def extra_state(self) -> dict[str, Any] | None:
        """Plain data its checkpoints carry beyond SB3's state (None: nothing)."""
        return None

    def load_extra_state(self, extra: dict[str, Any] | None) -> None:
        """Restore what :meth:`extra_state` saved (called after the model's tensors are loaded)."""

    def save_sidecar(self, stem: Path) -> None:
        """Write the algorithm's files beside a saved policy ``stem.zip`` (GAIfO: ``stem.disc.pt``)."""

    def load_sidecar(self, stem: Path) -> None:
        """Read back what :meth:`save_sidecar` wrote for a finished run's final model."""

    def select(self, model: Any) -> tuple[Any, dict[str, Any]]:
        """(the policy to evaluate, its ``selection.json`` record); default: the final model."""
        return model, {"selected": "final"}

    def meta(self) -> dict[str, Any]:
        """The algorithm's own meta keys (besides :data:`META_KEYS`)."""
        return {}

    # -- the lifecycle -----------------------------------------------------------------------------
    @property
    def final_dir(self) -> Path:
        return self.out_dir / "final"

    @property
    def ledger(self) -> WrittenFiles:
        """The files this run wrote (:mod:`algorithms.common.ledger`): only those are resumed from."""
        return WrittenFiles(self.out_dir)

    def policy_files(self, stem: Path) -> list[Path]:
        """``stem.zip`` and its sidecars (``stem.*``)."""
        return sorted(stem.parent.glob(stem.name + ".*")) if stem.parent.is_dir() else []

    def resume_files(self) -> list[Path]:
        """Files besides the final model that a finished run's reload reads (GAIfO: its selected policy)."""
        return []

    def save_policy(self, model: Any, stem: Path) -> None:
        """``stem.zip`` + the algorithm's sidecar; the zip last, so a zip means a complete pair; then both
        go into the run's ledger."""
        self.save_sidecar(stem)
        with atomic_path(stem.with_name(stem.name + ".zip")) as tmp:
            model.save(tmp)
        self.ledger.add(self.policy_files(stem))

    def _untrusted(self, paths: list[Path], what: str) -> bool:
        """Set ``paths`` aside (one warning line) if any was not written by this run; True when they were."""
        bad = self.ledger.untrusted(paths)
        if not bad:
            return False
        moved = self.ledger.set_aside(paths)
        logging.getLogger(__name__).warning(
            "%s: %s %s was not written by this run as it is now (not in %s); set aside to %s and trained again",
            self.out_dir, what, bad[0].name, self.ledger.path.name, moved[0].parent if moved else "?")
        return True

    def _make_venv(self) -> Any:
        from stable_baselines3.common.monitor import Monitor

        # the recorder lets a resumed run rebuild each env's episode in progress exactly (checkpoints.py)
        monitored = [lambda fn=fn: EpisodeStartRecorder(Monitor(fn())) for fn in self.env_fns()]
        venv = self.vec_env_class()(monitored)
        venv.seed(self.seed)
        return venv

    def _resume(self, model: Any) -> tuple[Path | None, bool]:
        """Load a finished run's final model or the newest checkpoint into ``model``: (what, was it final)."""
        final = self.final_dir / "model.zip"
        finals = [*self.policy_files(self.final_dir / "model"), *self.resume_files()]
        if final.is_file() and not self._untrusted(finals, "final model") \
                and saved_steps(final) >= self.config.total_steps:
            load_weights(model, final)  # tensors only, never unpickled
            self.load_sidecar(self.final_dir / "model")
            return final, True
        for ckpt in checkpoints_newest_first(self.out_dir / "checkpoints", name_prefix=self.checkpoint_prefix):
            files = [p for p in (ckpt.model_path, ckpt.extra_path, ckpt.replay_buffer_path) if p is not None]
            if self._untrusted(files, "checkpoint"):
                continue  # an older one this run wrote, or from scratch
            extra = load_checkpoint(ckpt, model)
            drop_log_rows_after(self.out_dir / "logs", ckpt.steps)
            self.load_extra_state(extra)
            return ckpt.model_path, False
        return None, False

    def run(self) -> tuple[Any, dict[str, Any]]:
        """Train (or resume, or reload) -> (the selected SB3 model, the run's meta dict)."""
        import torch
        from stable_baselines3.common.callbacks import CallbackList
        from stable_baselines3.common.utils import set_random_seed

        started = time.perf_counter()
        self.check_config()
        device = resolve_device(f"{self.checkpoint_prefix}.device", self.config.device)
        if self.torch_threads is not None:  # float sums depend on the thread count: a run's results too
            torch.set_num_threads(self.torch_threads)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        write_json(self.out_dir / "config.json", self.config.to_dict())

        set_random_seed(self.seed)
        venv = self._make_venv()
        try:
            self.setup(venv)
            model = self.build_model(venv, device)
            resumed_from, finished = self._resume(model)
            steps_before = int(model.num_timesteps)
            remaining = self.config.total_steps - steps_before
            if remaining > 0:
                model.set_logger(configure_logger(self.out_dir / "logs"))
                callbacks = [
                    *self.callbacks(model),
                    ResumableCheckpointCallback(self.out_dir / "checkpoints", self.config.checkpoint_every_steps,
                                                name_prefix=self.checkpoint_prefix, extra_state=self.extra_state,
                                                ledger=self.ledger),
                    EpisodeTermsCallback(self.out_dir / "logs" / "episodes.csv",
                                         learner_return=not self.rewards_relabelled),
                    TqdmCallback(self.config.total_steps, desc=f"{self.algorithm} seed {self.seed}",
                                 disable=not self.progress),
                ]
                model.learn(remaining, callback=CallbackList(callbacks), reset_num_timesteps=resumed_from is None,
                            log_interval=self.log_interval)
            if not finished:
                self.save_policy(model, self.final_dir / "model")
        finally:
            venv.close()
        total_steps = int(model.num_timesteps)  # before select(): loading another policy may reset the counters
        selected, selection = self.select(model)
        write_json(self.out_dir / "selection.json", selection)
        wall_s = time.perf_counter() - started
        taken = total_steps - steps_before
        meta = {
            "algorithm": self.algorithm,
            "seed": self.seed,
            "train_worlds": list(self.train_worlds),
            "demos": describe_demos(self.demos),
            "rig": str(self.worlds.rig_of(self.train_worlds[0])) if self.worlds and self.train_worlds else None,
            "encoder": None if self.worlds is None or self.worlds.encoder is None
            else str(getattr(self.worlds.encoder, "path", None)),
            "total_steps": total_steps,
            "resumed_from": None if resumed_from is None else str(resumed_from),
            "resumed_from_step": steps_before,
            "train_wall_s": wall_s,
            "steps_per_s": taken / wall_s if taken > 0 and wall_s > 0 else None,
            "device": str(model.device),
            "torch_threads": int(torch.get_num_threads()),
            "selected": selection["selected"],  # select() must say which policy it returns
            **selection,
            "config": self.config.to_dict(),
            "out_dir": str(self.out_dir),
            **self.meta(),
            **self.meta_extra,
        }
        write_json(self.out_dir / "meta.json", meta)
        return selected, meta

    def train(self) -> TrainedPolicy:
        """:meth:`run`, as a :class:`TrainedPolicy` evaluated on the training envs' observations."""
        if self.worlds is None:
            raise ValueError(f"{type(self).__name__}.train: no worlds given, so there is no eval env; use run()")
        model, meta = self.run()
        return TrainedPolicy(sb3_policy_fn(model), self.worlds.make, meta,
                             sample_fn=sb3_policy_fn(model, deterministic=False))


# -- the trainers' command lines -------------------------------------------------------------------
def add_run_arguments(parser: Any, section: str, example: str) -> None:
    """The options every trainer CLI has: ``--out``, ``--seed``, ``--set``, ``--rae-cpu``, ``--torch-threads``,
    ``--no-progress``."""
    parser.add_argument("--out", required=True, help="run folder (re-run to resume)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help=f"{section} override, e.g. --set {example} (repeatable; prefix rae. for the RAE)")
    parser.add_argument("--rae-cpu", action="store_true", help="start from RAEConfig.cpu() (small conv, 64 px)")
    parser.add_argument("--torch-threads", type=int, default=None, metavar="N",
                        help="torch threads for the run (default: torch's own; the benchmark's cells use 1)")
    parser.add_argument("--no-progress", action="store_true")


def configs_from_args(args: Any, config_cls: type, example: str) -> tuple[Any, Any]:
    """(the trainer's config, the RAE's) from ``--set`` and ``--rae-cpu``.

    Raises :class:`ConfigError` (one line) for a bad key or value and for a device this machine lacks,
    so a CLI refuses before it trains the RAE or anything else.
    """
    from algorithms.common.rae import RAEConfig
    from core.config import parse_overrides, split_prefixed

    own, rae = split_prefixed(parse_overrides(args.set, example), "rae")
    config = config_cls().apply(own)
    rae_config = (RAEConfig.cpu() if args.rae_cpu else RAEConfig()).apply(rae)
    resolve_device("device", config.device)
    if args.torch_threads is not None and args.torch_threads < 1:
        raise ConfigError(f"--torch-threads {args.torch_threads}: must be >= 1 (or left out for torch's default)")
    return config, rae_config


__all__ = ["META_KEYS", "Trainer", "add_run_arguments", "configs_from_args", "describe_demos", "resolve_device"]
