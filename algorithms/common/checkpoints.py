"""Checkpoints that let an interrupted SB3 run resume exactly where it stopped, and load without running code.

:class:`ResumableCheckpointCallback` writes, in this order (each through a temporary name and an atomic
``os.replace``)::

    <prefix>_<steps>_steps.replay_buffer.npz   (off-policy learners: the filled rows, plain arrays)
    <prefix>_<steps>_steps.extra.pt            (plain tensors/numbers only: RNG states, SB3 counters,
                                                how the episode in progress started, ``extra_state()``)
    <prefix>_<steps>_steps.zip                 (SB3's model zip; written last, so a zip means a full set)

Safety: nothing here unpickles. The ``.extra.pt`` is read with ``torch.load(weights_only=True)``, the
replay buffer with ``np.load(allow_pickle=False)``, and of the SB3 zip only its ``.pth`` tensor files are
read (``load_from_zip_file(load_data=False)``, itself ``weights_only``); the zip's cloudpickled ``data``
entry is never read (a few plain-JSON counters of a final model are, with ``json``). The caller builds
the model the way a fresh run does and :func:`load_checkpoint` / :func:`load_weights` fill it in. A file
that is not plain data fails with one line naming it (:class:`CheckpointError`).

Exact resume (off-policy, one env): a checkpoint is taken at the first episode end at or after each
multiple of ``every_steps``, at the next rollout start (after that step's gradient update, before the
next action). The env mid-episode (pybullet, highway-env, the reward's retrieval state) cannot be
serialised, but at an episode boundary the only env state that matters is how the next episode is
started; :class:`EpisodeStartRecorder` keeps that (the reset seed, or the env's RNG state before an
unseeded reset; WorldSwitchEnv then draws the same world and sub-env seed), and the resumed run starts
that episode again. With the replay buffer, optimisers, SAC's entropy coefficient, global RNGs (python,
numpy, torch), the action space's RNG and SB3's counters restored, the resumed run then takes the same
steps as the uninterrupted one (action noise, if any, is reset at every episode end and by ``learn``,
so it too starts where the uninterrupted run is). On-policy learners (PPO) checkpoint at the first rollout start (right
after the update) past each multiple, with their envs mid-episode: envs wrapped in
``EpisodeStartRecorder(Monitor(env))`` record the actions since their episode began and the resume
replays them (exact: weights, episodes, Monitor's returns); unwrapped envs restart from ``reset``.
What a callback accumulates across a rollout boundary is the caller's to save through ``extra_state``.
Why SAC waits for the episode end instead of replaying: a replay re-renders and re-scores up to a whole
episode (VOILA's reward is most of a step's cost), while waiting delays a checkpoint by at most one
episode, and a checkpoint at an episode start holds no env state but the start itself.
The naming follows SB3's ``CheckpointCallback``.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import json
import os
import random
import re
import zipfile
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from algorithms.common.ledger import WrittenFiles
from algorithms.common.logging_callbacks import EpisodeTermsCallback, TqdmCallback, configure_logger
from core.atomic import atomic_path

__all__ = [
    "Checkpoint",
    "CheckpointError",
    "checkpoints_newest_first",
    "EpisodeStartRecorder",
    "ResumableCheckpointCallback",
    "latest_checkpoint",
    "load_checkpoint",
    "load_weights",
    "read_plain",
    "rng_state",
    "restore_rng_state",
    "saved_steps",
    "EpisodeTermsCallback",
    "TqdmCallback",
    "configure_logger",
    "drop_log_rows_after",
]

FORMAT_VERSION = 2
_ZIP = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps\.zip$")
_BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
_SB3_COUNTERS = ("num_timesteps", "_n_updates", "_episode_num", "_current_progress_remaining")


class CheckpointError(RuntimeError):
    """A checkpoint or model file that cannot be loaded safely; the message is one line naming it."""


@dataclasses.dataclass(frozen=True)
class Checkpoint:
    """One complete checkpoint on disk."""

    model_path: Path
    extra_path: Path | None
    replay_buffer_path: Path | None
    steps: int


# ------------------------------------------------------------------------------ plain-data states
MESSAGE_CHARS = 200
"""How much of a library's error message a one-line error quotes."""


def _first_line(err: BaseException) -> str:
    """``Type: message`` on one line, cut at the last whole sentence within :data:`MESSAGE_CHARS` (torch's
    messages run over several lines and paragraphs; a cut mid-sentence reads as a different error)."""
    text = " ".join(str(err).split())
    if len(text) > MESSAGE_CHARS:
        head = text[:MESSAGE_CHARS]
        end = max(head.rfind(". "), head.rfind(": "))
        text = head[:end + 1] + " [...]" if end > 0 else head.rstrip() + " [...]"
    return f"{type(err).__name__}: {text}"


def _check_plain(obj: Any, where: str) -> None:
    """Raise TypeError unless ``obj`` is nested dicts/lists/tuples of tensors, numbers, strings, None."""
    if obj is None or isinstance(obj, (bool, int, float, str, torch.Tensor)):
        return
    if isinstance(obj, dict):
        for key, value in obj.items():
            if not isinstance(key, (str, int)):
                raise TypeError(f"{where}: key {key!r} is not a string or int")
            _check_plain(value, f"{where}[{key!r}]")
        return
    if isinstance(obj, (list, tuple)):
        for i, value in enumerate(obj):
            _check_plain(value, f"{where}[{i}]")
        return
    raise TypeError(f"{where}: {type(obj).__name__} is not plain data (tensors, numbers, strings, lists, dicts); "
                    "convert it (arrays: torch.from_numpy) before it goes into a checkpoint")


def _generator_state(gen: np.random.Generator) -> dict[str, Any]:
    """A numpy Generator's bit-generator state as plain data (arrays become tensors)."""
    state = copy.deepcopy(gen.bit_generator.state)
    return _arrays_to_tensors(state)


def _arrays_to_tensors(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return {"__ndarray__": torch.from_numpy(obj.astype(np.int64) if obj.dtype.kind in "iu" else obj.copy()),
                "dtype": str(obj.dtype)}
    if isinstance(obj, dict):
        return {k: _arrays_to_tensors(v) for k, v in obj.items()}
    return obj


def _tensors_to_arrays(obj: Any) -> Any:
    if isinstance(obj, dict) and "__ndarray__" in obj:
        return obj["__ndarray__"].numpy().astype(obj["dtype"])
    if isinstance(obj, dict):
        return {k: _tensors_to_arrays(v) for k, v in obj.items()}
    return obj


def _set_generator_state(gen: np.random.Generator, state: dict[str, Any]) -> None:
    gen.bit_generator.state = _tensors_to_arrays(state)


def rng_state() -> dict[str, Any]:
    """The global RNG states SB3 and torch draw from, as plain data (python, numpy, torch CPU, CUDA)."""
    version, internal, gauss = random.getstate()
    np_state = np.random.get_state(legacy=False)
    state = {"python": [version, list(internal), gauss], "numpy": _arrays_to_tensors(np_state),
             "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["torch_cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng_state(state: dict[str, Any]) -> None:
    version, internal, gauss = state["python"]
    random.setstate((int(version), tuple(int(x) for x in internal), gauss))
    np.random.set_state(_tensors_to_arrays(state["numpy"]))
    torch.set_rng_state(state["torch"])
    if "torch_cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["torch_cuda"])


def read_plain(path: str | os.PathLike, what: str = "file", fix: str = "delete it") -> Any:
    """``torch.load(path, weights_only=True)``: tensors and plain Python data only, never code.

    Raises :class:`CheckpointError` (one line naming the file and ``fix``) for anything else, e.g. a
    planted pickle, or a checkpoint of the pickled format 1.
    """
    path = Path(path)
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # UnpicklingError, EOFError, RuntimeError (bad zip), ...: all mean "not ours"
        raise CheckpointError(f"{what} {path} is not a plain tensor file ({_first_line(err)}); {fix}") from None


# ----------------------------------------------------------------------------- episode starts
class EpisodeStartRecorder(gymnasium.Wrapper):
    """Remembers how the current episode started and the actions taken since, so that a resumed run can
    rebuild the episode in progress exactly: reset as recorded, then replay the actions.

    A reset with a seed records the seed; an unseeded one (SB3's auto-reset) records the unwrapped env's
    ``np_random`` state just before it. :meth:`start_again` makes the next reset replay the record, whatever
    seed it is given, and return the observation after the last replayed action. Exact for envs whose
    episode is a function of that RNG (or seed) and the actions, e.g. a WorldSwitchEnv (it seeds each
    sub-env explicitly). Wrap it outside ``Monitor`` so that Monitor's episode return is rebuilt too.
    """

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        self._start: dict[str, Any] | None = None
        self._actions: list[np.ndarray] = []
        self._pending: dict[str, Any] | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        replay = None
        if self._pending is not None:
            replay, self._pending = self._pending, None
            seed = replay["seed"]
            if replay["rng"] is not None:
                _set_generator_state(self.env.unwrapped.np_random, replay["rng"])
        rng = None if seed is not None else _generator_state(self.env.unwrapped.np_random)
        self._start = {"seed": None if seed is None else int(seed), "rng": rng}
        self._actions = []
        obs, info = self.env.reset(seed=seed, options=options)
        for i, action in enumerate(replay["actions"].numpy() if replay is not None else []):
            obs, _, terminated, truncated, info = self.step(action)
            if terminated or truncated:
                raise RuntimeError(f"resume: the recorded episode ended at replayed step {i + 1} of "
                                   f"{len(replay['actions'])}; the env is not deterministic given seed and actions")
        return obs, info

    def step(self, action):
        self._actions.append(np.array(action, copy=True))
        return self.env.step(action)

    def episode_start(self) -> dict[str, Any] | None:
        """Plain-data record of the current episode: its start and the actions since (None before a reset)."""
        if self._start is None:
            return None
        shape = (len(self._actions), *self.action_space.shape)
        actions = np.stack(self._actions) if self._actions else np.zeros(shape, self.action_space.dtype)
        return {**copy.deepcopy(self._start), "actions": torch.from_numpy(actions)}

    def start_again(self, start: dict[str, Any]) -> None:
        """The next reset rebuilds the episode recorded by :meth:`episode_start` (in this or another process)."""
        self._pending = copy.deepcopy(start)


def _env_starts(model: Any) -> list[dict[str, Any] | None] | None:
    venv = model.get_env()
    if venv is None or not venv.has_attr("episode_start"):
        return None
    return list(venv.env_method("episode_start"))


def _restart_episodes(model: Any, starts: list[dict[str, Any] | None]) -> None:
    venv = model.get_env()
    if venv is None or not venv.has_attr("start_again") or len(starts) != venv.num_envs:
        return  # an env without the recorder: SB3 resets it on learn (not an exact resume)
    for i, start in enumerate(starts):
        if start is not None:
            venv.env_method("start_again", start, indices=[i])
    model._last_obs = venv.reset()
    # as SB3 left it: an env starts an episode on its next step iff its last step ended one (no actions since)
    model._last_episode_starts = np.array([s is None or len(s["actions"]) == 0 for s in starts], dtype=bool)


# ------------------------------------------------------------------------------ replay buffer
def _save_replay_buffer(buffer: Any, path: Path) -> None:
    if type(buffer) is not ReplayBuffer:
        raise TypeError(f"checkpoint: replay buffer {type(buffer).__name__} is not supported (only SB3's ReplayBuffer)")
    n = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {name: getattr(buffer, name)[:n] for name in _BUFFER_FIELDS if getattr(buffer, name, None) is not None}
    with atomic_path(path) as tmp:
        np.savez(tmp, pos=np.int64(buffer.pos), full=np.bool_(buffer.full), **arrays)


def _load_replay_buffer(buffer: Any, path: Path) -> None:
    try:
        with np.load(path, allow_pickle=False) as data:
            pos, full = int(data["pos"]), bool(data["full"])
            n = buffer.buffer_size if full else pos
            for name in _BUFFER_FIELDS:
                target = getattr(buffer, name, None)
                if target is None:
                    continue
                array = data[name]
                if array.shape != target[:n].shape or array.dtype != target.dtype:
                    raise ValueError(f"{name} is {array.dtype}{list(array.shape)}, the model needs "
                                     f"{target.dtype}{list(target[:n].shape)}")
                target[:n] = array
    except Exception as err:
        raise CheckpointError(f"replay buffer {path} cannot be loaded ({_first_line(err)}); "
                              "delete the checkpoint folder to retrain from scratch") from None
    buffer.pos, buffer.full = pos, full


# -------------------------------------------------------------------------------- model weights
def _zip_tensors(path: Path, device: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    from stable_baselines3.common.save_util import load_from_zip_file

    try:  # load_data=False: only the zip's .pth files, each through torch.load(weights_only=True)
        _, params, variables = load_from_zip_file(path, load_data=False, device=device)
    except Exception as err:
        raise CheckpointError(f"model {path} is not a plain SB3 model zip ({_first_line(err)}); "
                              "delete it to retrain") from None
    return params, variables or {}


def _zip_counters(path: Path) -> dict[str, Any]:
    """The plain-JSON counters of an SB3 zip's ``data`` entry (json only: never its cloudpickled items)."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data").decode())
    except Exception as err:
        raise CheckpointError(f"model {path} has no readable data entry ({_first_line(err)}); delete it to retrain") from None
    return {k: data[k] for k in ("num_timesteps", "_n_updates", "_episode_num")
            if isinstance(data.get(k), int) and not isinstance(data.get(k), bool)}


def saved_steps(path: str | os.PathLike) -> int:
    """Env steps an SB3 model zip was saved at (its ``num_timesteps``; read as JSON, never unpickled)."""
    return int(_zip_counters(Path(path)).get("num_timesteps", 0))


def load_weights(model: Any, path: str | os.PathLike, counters: bool = True) -> Any:
    """Fill a freshly built SB3 ``model`` with the weights, optimiser states and torch variables
    (SAC's ``log_ent_coef``) of the zip at ``path``; with ``counters``, also its step/update counts.

    The model must be built with the same architecture as the saved one; returns ``model``.
    """
    from stable_baselines3.common.save_util import recursive_getattr
    from stable_baselines3.common.utils import get_device

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"model {path} is missing; delete the run folder's checkpoints to retrain")
    params, variables = _zip_tensors(path, get_device(model.device))
    try:
        model.set_parameters(params, exact_match=True, device=model.device)
        expected = set(model._get_torch_save_params()[1])
        if set(variables) != expected:
            raise ValueError(f"torch variables {sorted(variables)}, the model has {sorted(expected)}")
        with torch.no_grad():
            for name, value in variables.items():
                recursive_getattr(model, name).copy_(value)  # in place: optimisers hold these tensors
    except CheckpointError:
        raise
    except Exception as err:
        raise CheckpointError(f"model {path} does not fit this model ({_first_line(err)}); "
                              "delete it to retrain") from None
    if counters:
        for name, value in _zip_counters(path).items():
            setattr(model, name, value)
    return model


# ---------------------------------------------------------------------------------- callback
class ResumableCheckpointCallback(BaseCallback):
    """Save model (+ replay buffer) (+ RNG, counters, episode start and ``extra_state()``) when due.

    save_dir: checkpoint folder. extra_state: called at save time; its dict must be plain data (tensors,
    numbers, strings, lists, dicts) and goes into the ``.extra.pt`` under ``"extra"`` (GAIfO: its
    discriminator and bookkeeping). keep_last: older complete sets beyond this many are deleted.
    Due: once ``model.num_timesteps`` has passed the next multiple of ``every_steps`` (so the schedule
    continues across a resume); off-policy with one env it also waits for the episode to end (see the
    module docstring), so a checkpoint may come up to one episode later than the multiple.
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
        ledger: WrittenFiles | None = None,
    ):
        """ledger: the run's record of the files it wrote (:mod:`algorithms.common.ledger`); each complete
        checkpoint is added to it, each pruned one removed."""
        super().__init__(verbose)
        self.ledger = ledger
        if every_steps < 1:
            raise ValueError(f"checkpoint every_steps must be >= 1, got {every_steps}")
        self.save_dir = Path(save_dir)
        self.every_steps = int(every_steps)
        self.name_prefix = name_prefix
        self.save_replay_buffer = save_replay_buffer
        self.extra_state = extra_state
        self.keep_last = keep_last
        self._next_due = every_steps
        self._episode_ended = False

    def _init_callback(self) -> None:
        self.save_dir.mkdir(parents=True, exist_ok=True)
        # a resumed run continues the schedule rather than saving again at once
        self._next_due = (self.model.num_timesteps // self.every_steps + 1) * self.every_steps

    def _waits_for_episode_end(self) -> bool:
        return isinstance(self.model, OffPolicyAlgorithm) and self.model.get_env().num_envs == 1

    def _on_step(self) -> bool:
        self._episode_ended = bool(np.all(self.locals.get("dones", [False])))
        return True

    # Saved at a rollout start: after the previous rollout's update (off-policy: its gradient steps; on-policy:
    # the PPO update), before the next action, so a resumed run's first act is exactly the next one.
    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps < self._next_due:
            return
        if self._waits_for_episode_end() and not self._episode_ended:
            return
        self.save_now()

    def save_now(self, model: Any | None = None) -> Checkpoint:
        """Write a checkpoint of ``model`` (default: the training model) at its current step count."""
        model = model or self.model
        steps = int(model.num_timesteps)
        base = self.save_dir / f"{self.name_prefix}_{steps}_steps"
        rb_path = None
        if self.save_replay_buffer and getattr(model, "replay_buffer", None) is not None:
            rb_path = base.with_name(base.name + ".replay_buffer.npz")
            _save_replay_buffer(model.replay_buffer, rb_path)
        extra_path = base.with_name(base.name + ".extra.pt")
        payload = {
            "format": FORMAT_VERSION,
            "steps": steps,
            "rng": rng_state(),
            "action_space_rng": _generator_state(model.action_space.np_random),
            "sb3": {name: getattr(model, name) for name in _SB3_COUNTERS},
            "ep_info_buffer": [dict(info) for info in (model.ep_info_buffer or [])],
            "ep_success_buffer": list(model.ep_success_buffer or []),
            "episode_starts": _env_starts(model),
            "extra": self.extra_state() if self.extra_state else None,
        }
        _check_plain(payload, "checkpoint")
        with atomic_path(extra_path) as tmp:
            torch.save(payload, tmp)
        model_path = base.with_name(base.name + ".zip")
        with atomic_path(model_path) as tmp:
            model.save(tmp)
        if self.ledger is not None:  # after the zip: a set is recorded only once it is complete
            self.ledger.add([p for p in (rb_path, extra_path, model_path) if p is not None])
        self._next_due = (steps // self.every_steps + 1) * self.every_steps
        self._prune()
        if self.verbose:
            print(f"checkpoint: {model_path}")
        return Checkpoint(model_path, extra_path, rb_path, steps)

    def _prune(self) -> None:
        found = _checkpoints(self.save_dir, self.name_prefix)
        for old in found[: max(0, len(found) - self.keep_last)]:
            paths = [p for p in (old.model_path, old.extra_path, old.replay_buffer_path) if p is not None]
            for path in paths:
                path.unlink(missing_ok=True)
            if self.ledger is not None:
                self.ledger.remove(paths)


def _checkpoints(directory: Path, name_prefix: str | None) -> list[Checkpoint]:
    out = []
    for path in directory.glob("*_steps.zip"):
        match = _ZIP.match(path.name)
        if not match or (name_prefix is not None and match["prefix"] != name_prefix):
            continue
        stem = path.name[: -len(".zip")]
        extra = path.with_name(stem + ".extra.pt")
        rb = path.with_name(stem + ".replay_buffer.npz")
        out.append(Checkpoint(path, extra if extra.exists() else None, rb if rb.exists() else None, int(match["steps"])))
    return sorted(out, key=lambda c: c.steps)


def checkpoints_newest_first(directory: str | os.PathLike, name_prefix: str | None = None) -> list[Checkpoint]:
    """Every complete checkpoint in ``directory``, the newest first (empty when there is none or no folder)."""
    directory = Path(directory)
    return list(reversed(_checkpoints(directory, name_prefix))) if directory.is_dir() else []


def latest_checkpoint(directory: str | os.PathLike, name_prefix: str | None = None) -> Checkpoint | None:
    """The newest complete checkpoint in ``directory`` (None when there is none or no folder)."""
    directory = Path(directory)
    if not directory.is_dir():
        return None
    found = _checkpoints(directory, name_prefix)
    return found[-1] if found else None


def load_checkpoint(checkpoint: Checkpoint, model: Any, restore_rng: bool = True) -> dict[str, Any] | None:
    """Restore ``checkpoint`` into ``model``, an SB3 model built exactly as the run that saved it built its
    own (same class, hyperparameters, env); returns ``extra`` (what ``extra_state()`` gave, or None).

    Restores weights, optimisers and torch variables, the replay buffer, SB3's counters and episode
    buffers, the action space's RNG, restarts each env's episode as recorded (envs wrapped in
    :class:`EpisodeStartRecorder`) and, last, the global RNGs. Continue with
    ``model.learn(total_steps - model.num_timesteps, reset_num_timesteps=False)``.
    """
    if isinstance(model, type) or not hasattr(model, "set_parameters"):
        raise TypeError("load_checkpoint(checkpoint, model): pass the SB3 model built as a fresh run builds it "
                        "(not its class); the checkpoint's tensors are loaded into it")
    if checkpoint.extra_path is None:
        raise CheckpointError(f"checkpoint {checkpoint.model_path} has no .extra.pt beside it; "
                              "delete the checkpoint folder to retrain from scratch")
    payload = read_plain(checkpoint.extra_path, "checkpoint", "delete the checkpoint folder to retrain from scratch")
    if not isinstance(payload, dict) or payload.get("format") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {checkpoint.extra_path} is not a format-{FORMAT_VERSION} checkpoint; "
                              "delete the checkpoint folder to retrain from scratch")
    load_weights(model, checkpoint.model_path, counters=False)
    if getattr(model, "replay_buffer", None) is not None:
        if checkpoint.replay_buffer_path is None:
            raise CheckpointError(f"checkpoint {checkpoint.model_path} has no replay buffer beside it; "
                                  "delete the checkpoint folder to retrain from scratch")
        _load_replay_buffer(model.replay_buffer, checkpoint.replay_buffer_path)
    try:
        for name, value in payload["sb3"].items():
            if name in _SB3_COUNTERS:
                setattr(model, name, value)
        window = model._stats_window_size
        model.ep_info_buffer = deque(payload["ep_info_buffer"], maxlen=window)
        model.ep_success_buffer = deque(payload["ep_success_buffer"], maxlen=window)
        if payload["episode_starts"] is not None:
            _restart_episodes(model, payload["episode_starts"])
        _set_generator_state(model.action_space.np_random, payload["action_space_rng"])
        if restore_rng:
            restore_rng_state(payload["rng"])
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"checkpoint {checkpoint.extra_path} is incomplete ({_first_line(err)}); "
                              "delete the checkpoint folder to retrain from scratch") from None
    return payload["extra"]


def drop_log_rows_after(log_dir: str | os.PathLike, steps: int) -> None:
    """Drop the rows a killed run logged after its last checkpoint from ``progress.csv`` (SB3's
    ``time/total_timesteps``) and ``episodes.csv`` (``step``), so the resumed run's rows are not doubled."""
    for name, column in (("progress.csv", "time/total_timesteps"), ("episodes.csv", "step")):
        path = Path(log_dir) / name
        if not path.is_file():
            continue
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            rows = list(reader)
        if header is None or column not in header:
            continue
        i = header.index(column)
        kept = [r for r in rows if i >= len(r) or not r[i] or float(r[i]) <= steps]
        if len(kept) == len(rows):
            continue
        with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(header)
            writer.writerows(kept)
