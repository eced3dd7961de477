"""``gaifo-sac``: GAIfO's discriminator on VOILA's SAC learner (off-policy adversarial imitation from
observation, as DAC, Kostrikov et al. 2019, does it with actions; Orsini et al. 2021 find off-policy far
more sample-efficient than on-policy PPO).

Everything of the learner is VOILA's (:meth:`algorithms.voila.train.VoilaTrainer.build_model`'s SB3 SAC and
its ``voila.*`` settings and budget; policy input ``[z_t, z_{t-1}, a_{t-1}]``; the world's done events; the
final policy is evaluated), everything of the reward is GAIfO's (``gaifo.*``: the transition window, input
standardisation, gradient penalty, augmentation, reward transform, absorbing mode). So ``gaifo-sac`` against
``voila`` compares two rewards on one learner, which the paper's PPO/SAC split cannot.

- **Windows**: a replay transition ``(obs, next_obs)`` holds ``z_{t-1}, z_t`` (obs) and ``z_{t+1}``
  (next_obs; SB3 stores the terminal observation at an episode end), i.e. exactly D's default window
  ``(z_{t-1}, z_t, z_{t+1})`` (``gaifo.disc_frames=2``: ``(z_t, z_{t+1})``); ``disc_frame_stride`` must be 1.
- **D rounds**: from SAC's ``learning_starts`` on, every ``gaifo.sac_disc_every_steps`` env steps, D takes
  ``gaifo.disc_updates_per_round`` steps on replay-buffer windows (uniform over the buffer, as DAC samples)
  against expert windows, augmented as in ``gaifo`` when ``gaifo.disc_shift_px`` etc. are set (the buffer
  then keeps the frames behind each window, uint8 at the policy's resolution).
- **Rewards**: the env's reward is never stored (the buffer keeps 0); every sampled batch's rewards are
  recomputed from the *current* D on the unaugmented latents (:class:`DiscriminatorReplayBuffer`).
- **Episode ends** (DAC's absorbing-state rule, in closed form): a termination (crash, off-road; not a
  time limit, which SAC bootstraps as usual) continues in the absorbing state A. DAC stores the transitions
  ``s_T -> A`` and ``A -> A`` with an indicator in the observation and lets the critic learn V(A). Here the
  policy input stays VOILA's (no indicator), and since nothing the agent does in A changes what follows,
  the value of A under D's reward is computed exactly and added to the terminal transition's reward, which
  keeps ``done=1`` (no bootstrap from the terminal observation): with ``gaifo.absorbing_mode=dac`` the
  infinite tail ``sum_j gamma^j r_j + gamma^(m+1) r_AA / (1 - gamma)``
  (:func:`~algorithms.gaifo.transitions.absorbing_value`), with ``fixed_length`` (the default, as ``gaifo``)
  the tail up to the time limit, ``sum_{j=1..T-t} gamma^j r_j``. D trains on the tails' windows like
  ``gaifo`` does (one copy each for ``dac``, T - t for ``fixed_length``), recomputed from the current D at
  every sample. ``gaifo.absorbing=false``: a termination just ends the episode.
- **Not resumable mid-run**: the buffer's extra arrays are not in the common checkpoint format, so the run
  writes no intermediate checkpoints (a killed cell trains again); a finished run reloads as any other.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from algorithms.common.checkpoints import read_plain
from algorithms.common.multiworld import WorldSwitchEnv
from algorithms.common.policy import PolicyEnvs, TrainedPolicy
from algorithms.common.trainer import Trainer
from algorithms.gaifo.augment import FrameWindows, tail_frame_windows
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.discriminator import DiscriminatorTrainer
from algorithms.gaifo.transitions import Transitions, absorbing_tail, absorbing_value, fixed_length_tail
from algorithms.voila.config import VoilaConfig
from core.atomic import atomic_path
from core.config import Config, require

NO_CHECKPOINTS = 10**15
"""``checkpoint_every_steps`` of a gaifo-sac run: never reached (see the module docstring)."""


@dataclasses.dataclass
class GaifoSacConfig(Config):
    """The two sections gaifo-sac reads: VOILA's SAC (``sac``) and GAIfO's discriminator (``disc``)."""

    sac: VoilaConfig = dataclasses.field(default_factory=VoilaConfig)
    """SAC settings and budget (``voila.*`` in the harness; its ``reward`` section is unused)."""
    disc: GaifoConfig = dataclasses.field(default_factory=GaifoConfig)
    """Discriminator, windows, augmentation, reward transform, absorbing mode (``gaifo.*``; PPO's unused)."""

    @property
    def total_steps(self) -> int:
        return self.sac.total_steps

    @property
    def checkpoint_every_steps(self) -> int:
        return NO_CHECKPOINTS

    @property
    def device(self) -> str:
        return self.sac.device

    def validate(self) -> None:
        self.sac.validate()
        self.disc.validate()
        require(self.disc.disc_frame_stride == 1 and self.disc.disc_frames in (2, 3),
                "gaifo-sac reads D's window from one replay transition: needs gaifo.disc_frame_stride=1 and "
                f"gaifo.disc_frames 2 or 3, got {self.disc.disc_frame_stride} and {self.disc.disc_frames}")
        require(not self.disc.disc_motion_features or self.disc.disc_input_norm,
                "gaifo.disc_motion_features needs gaifo.disc_input_norm=true")
        require(self.disc.reward_source == "discriminator", "gaifo-sac: gaifo.reward_source must be discriminator "
                "(the SAC oracle is the `oracle` entry)")
        require(not self.disc.absorbing or self.disc.absorbing_mode == "fixed_length" or self.sac.gamma < 1.0,
                "gaifo-sac: dac absorbing states need voila.gamma < 1")


def transition_windows(obs: np.ndarray, next_obs: np.ndarray, latent_dim: int, n_frames: int) -> np.ndarray:
    """D's windows of replay transitions: obs / next_obs float [B, 2L + 2] (``[z_t, z_{t-1}, a_{t-1}]``) ->
    float32 [B, n_frames, L]: ``(z_{t-1}, z_t, z_{t+1})`` for 3 frames, ``(z_t, z_{t+1})`` for 2."""
    L = latent_dim
    slots = [obs[:, L: 2 * L], obs[:, :L], next_obs[:, :L]][3 - n_frames:]
    return np.stack(slots, axis=1).astype(np.float32)


def tail_value(tail_rewards: np.ndarray, remaining: int | None, gamma: float) -> float:
    """Discounted value, seen from the terminal step, of a termination's absorbing tail.

    tail_rewards float [m + 1]: D's rewards of :func:`~algorithms.gaifo.transitions.absorbing_tail`'s windows
    (the last is A -> A). remaining None: DAC's infinite tail; else the fixed-length tail of ``remaining``
    windows (window j is ``tail[min(j, m)]``, as :func:`~algorithms.gaifo.transitions.fixed_length_tail`)."""
    r = np.asarray(tail_rewards, dtype=np.float64)
    if remaining is None:
        return absorbing_value(r, gamma)
    j = np.arange(int(remaining))
    return float(np.sum(gamma ** (j + 1) * r[np.minimum(j, len(r) - 1)]))


class DiscriminatorReplayBuffer(ReplayBuffer):
    """SB3's ReplayBuffer whose sampled rewards come from the current discriminator.

    :meth:`attach` gives it the discriminator and the rules; until then it behaves as SB3's. It keeps, per
    transition, whether it ended in a termination and how many steps the time limit had left (for the
    absorbing tail), and, with augmented D inputs, the frames behind the window (``info["policy_frames"]``).
    """

    disc: DiscriminatorTrainer | None = None

    def attach(self, disc: DiscriminatorTrainer, config: GaifoSacConfig, latent_dim: int,
               time_limit: int | None, keep_frames: bool) -> None:
        self.disc, self.gconfig, self.latent_dim = disc, config.disc, int(latent_dim)
        self.gamma = float(config.sac.gamma)
        self.time_limit = time_limit
        self.keep_frames = bool(keep_frames)
        self.terminal = np.zeros((self.buffer_size, self.n_envs), dtype=bool)
        self.remaining = np.zeros((self.buffer_size, self.n_envs), dtype=np.int64)
        self.window_frames: np.ndarray | None = None  # uint8 [buffer, n_envs, n_frames, H, W, 3], lazily

    @property
    def size_filled(self) -> int:
        return self.buffer_size if self.full else self.pos

    def add(self, obs, next_obs, action, reward, done, infos) -> None:
        if self.disc is not None:
            pos = self.pos
            n = self.gconfig.disc_frames
            for i, info in enumerate(infos):
                ended = bool(done[i]) and not info.get("TimeLimit.truncated", False)
                self.terminal[pos, i] = ended and self.gconfig.absorbing
                if self.terminal[pos, i] and self.gconfig.absorbing_mode == "fixed_length":
                    if self.time_limit is None or "episode" not in info:
                        raise ValueError("gaifo-sac with absorbing_mode=fixed_length needs the time limit and "
                                         "Monitor's episode length; wrap the env in Monitor")
                    self.remaining[pos, i] = max(self.time_limit - int(info["episode"]["l"]), 0)
                if self.keep_frames:
                    frames = np.asarray(info["policy_frames"])[-n:]
                    if self.window_frames is None:
                        self.window_frames = np.zeros((self.buffer_size, self.n_envs, *frames.shape), np.uint8)
                    self.window_frames[pos, i] = frames
            reward = np.zeros_like(np.asarray(reward, dtype=np.float32))  # the env's reward is never kept
        super().add(obs, next_obs, action, reward, done, infos)

    # -- what D judges -------------------------------------------------------------------------------
    def _tail(self, window: np.ndarray, remaining: int) -> Transitions:
        n = self.gconfig.disc_frames
        if self.gconfig.absorbing_mode == "fixed_length":
            return fixed_length_tail(window, remaining, n, 1)
        return absorbing_tail(window, n, 1)

    def agent_data(self) -> tuple[Transitions, FrameWindows | None]:
        """Every stored transition's window plus each termination's absorbing tail (D's agent data), and
        the frames behind them when D is augmented."""
        n_rows = self.size_filled
        obs = self.observations[:n_rows].reshape(-1, self.observations.shape[-1])
        nxt = self.next_observations[:n_rows].reshape(-1, self.observations.shape[-1])
        z = transition_windows(obs, nxt, self.latent_dim, self.gconfig.disc_frames)
        parts = [Transitions(z, np.zeros(z.shape[:2], dtype=bool))]
        frame_parts = []
        if self.keep_frames:
            wf = self.window_frames[:n_rows]
            frame_parts.append(FrameWindows.of_windows(wf.reshape(-1, *wf.shape[2:])))
        terminal = self.terminal[:n_rows].reshape(-1)
        remaining = self.remaining[:n_rows].reshape(-1)
        for row in np.flatnonzero(terminal):
            tail = self._tail(z[row], int(remaining[row]))
            if len(tail):
                parts.append(tail)
                if self.keep_frames:
                    fixed = self.gconfig.absorbing_mode == "fixed_length"
                    frame_parts.append(tail_frame_windows(wf.reshape(-1, *wf.shape[2:])[row],
                                                          int(remaining[row]) if fixed else None,
                                                          self.gconfig.disc_frames, 1))
        return Transitions.concat(parts), (FrameWindows.concat(frame_parts) if self.keep_frames else None)

    def rewards_of(self, obs: np.ndarray, next_obs: np.ndarray, terminal: np.ndarray,
                   remaining: np.ndarray) -> np.ndarray:
        """The current D's reward of transitions (float32 [B]), a termination's absorbing tail included."""
        z = transition_windows(obs, next_obs, self.latent_dim, self.gconfig.disc_frames)
        rewards = self.disc.reward(Transitions(z, np.zeros(z.shape[:2], dtype=bool))).astype(np.float64)
        for b in np.flatnonzero(terminal):
            tail = absorbing_tail(z[b], self.gconfig.disc_frames, 1)
            fixed = self.gconfig.absorbing_mode == "fixed_length"
            rewards[b] += tail_value(self.disc.reward(tail), int(remaining[b]) if fixed else None, self.gamma)
        return rewards.astype(np.float32)

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> ReplayBufferSamples:
        if self.disc is None:
            return super()._get_samples(batch_inds, env)
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))  # as SB3 draws them
        obs = self.observations[batch_inds, env_indices, :]
        next_obs = self.next_observations[batch_inds, env_indices, :]
        rewards = self.rewards_of(obs, next_obs, self.terminal[batch_inds, env_indices],
                                  self.remaining[batch_inds, env_indices])
        data = (
            self._normalize_obs(obs, env),
            self.actions[batch_inds, env_indices, :],
            self._normalize_obs(next_obs, env),
            (self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])).reshape(-1, 1),
            self._normalize_reward(rewards.reshape(-1, 1), env),
        )
        return ReplayBufferSamples(*tuple(map(self.to_torch, data)))


class DiscriminatorRounds(BaseCallback):
    """D's rounds during SAC (from ``learning_starts``, every ``gaifo.sac_disc_every_steps`` env steps) and
    the round log: ``gaifo/disc_*`` as ``gaifo`` logs them, ``gaifo/<reward check>``, and per finished
    episode ``returns/env_return`` (Monitor's) and ``returns/imitation_return`` (the current D's return of
    the episode's transitions as the buffer holds them)."""

    def __init__(self, trainer: GaifoSacTrainer):
        super().__init__()
        self.trainer = trainer

    def _round_due(self) -> bool:
        c = self.trainer.config
        steps = int(self.model.num_timesteps)
        start = max(int(c.sac.learning_starts), 1)
        return steps >= start and (steps - start) % c.disc.sac_disc_every_steps == 0

    def _on_step(self) -> bool:
        buffer: DiscriminatorReplayBuffer = self.model.replay_buffer
        dones = self.locals["dones"]
        for i, info in enumerate(self.locals["infos"]):
            if dones[i] and "episode" in info:
                self.logger.record_mean("returns/env_return", float(info["episode"]["r"]))
                self.logger.record_mean("returns/imitation_return", self._episode_return(buffer, i, info))
        if self._round_due() and buffer.size_filled > 0:
            self.trainer.disc_round(self.logger, int(self.model.num_timesteps))
        return True

    def _episode_return(self, buffer: DiscriminatorReplayBuffer, env: int, info: dict) -> float:
        """The episode's D return; its last transition (this step's) is not stored yet, so it is taken from
        the locals. Episodes longer than the buffer are scored on what it still holds."""
        length = int(info["episode"]["l"])
        rows = (buffer.pos - np.arange(length - 1, 0, -1)) % buffer.buffer_size
        obs = np.concatenate([buffer.observations[rows, env], self.model._last_obs[env: env + 1]])
        terminal_obs = np.asarray(info["terminal_observation"], dtype=np.float32)[None]
        nxt = np.concatenate([buffer.next_observations[rows, env], terminal_obs])
        ended = not info.get("TimeLimit.truncated", False) and buffer.gconfig.absorbing
        terminal = np.zeros(len(obs), dtype=bool)
        terminal[-1] = ended
        remaining = np.zeros(len(obs), dtype=np.int64)
        if buffer.time_limit is not None:
            remaining[-1] = max(buffer.time_limit - length, 0)
        return float(np.sum(buffer.rewards_of(obs, nxt, terminal, remaining)))


class GaifoSacTrainer(Trainer):
    """VOILA's SAC (its settings, env pipeline and budget) on a GAIfO discriminator's reward."""

    checkpoint_prefix = "gaifo_sac"
    log_interval = 10

    @property
    def rewards_relabelled(self) -> bool:
        """Always: the replay buffer scores every sampled transition with the current D."""
        return True

    def __init__(self, config: GaifoSacConfig, train_worlds: Sequence[str], expert: Transitions, encoder: Any,
                 out_dir: str | os.PathLike, seed: int, rig: Any = None, expert_frames: FrameWindows | None = None,
                 time_limit: int | None = None, reward_check: Callable[[DiscriminatorTrainer], dict] | None = None,
                 env_fns: Sequence[Callable[[], Any]] | None = None, **kwargs: Any):
        """expert: the demonstrations' windows; expert_frames: the frames behind them (augmented D).
        time_limit: the episodes' time limit T [steps] (fixed-length absorbing tails). env_fns: ready-made
        policy envs instead of the worlds' (tests; they must give ``info["policy_frames"]`` when augmenting)."""
        train_worlds = list(train_worlds)
        if not train_worlds and env_fns is None:
            raise ValueError("gaifo-sac: train_worlds is empty; pass at least one world id, e.g. voila/Road-01-v0")
        kwargs.setdefault("algorithm", "gaifo-sac")
        augment = expert_frames is not None
        worlds = None if encoder is None else PolicyEnvs(
            rig=rig, encoder=encoder, max_episode_steps=config.sac.max_episode_steps, frame_window=3 if augment else 0,
            action_slot=config.sac.policy_action)
        super().__init__(config, out_dir, seed, worlds=worlds, train_worlds=train_worlds, **kwargs)
        self.expert, self.expert_frames, self.encoder = expert, expert_frames, encoder
        self.latent_dim = int(expert.latent_dim)
        self.time_limit, self.reward_check = time_limit, reward_check
        self._env_fns = None if env_fns is None else list(env_fns)
        self.disc: DiscriminatorTrainer | None = None
        self.reward_checks: list[dict[str, float]] = []
        self.rounds = 0

    def env_fns(self) -> list[Callable[[], Any]]:
        if self._env_fns is not None:
            return self._env_fns
        worlds, ids = self.worlds, list(self.train_worlds)
        return [lambda: WorldSwitchEnv([worlds.make(w) for w in ids], ids)]

    def setup(self, venv: Any) -> None:
        if venv.observation_space.shape[0] < 2 * self.latent_dim:
            raise ValueError("gaifo-sac: the policy observation is smaller than 2 * latent_dim; wrap the env in "
                             "LatentHistoryWrapper with the demonstration's encoder")
        self.disc = DiscriminatorTrainer(self.latent_dim, self.expert, self.config.disc, seed=self.seed,
                                         expert_frames=self.expert_frames, encoder=self.encoder)

    def build_model(self, venv: Any, device: str) -> Any:
        from stable_baselines3 import SAC

        c = self.config.sac
        ent_coef = c.ent_coef if c.ent_coef.startswith("auto") else float(c.ent_coef)
        model = SAC("MlpPolicy", venv, learning_rate=c.learning_rate, buffer_size=c.buffer_size,
                    learning_starts=c.learning_starts, batch_size=c.batch_size, gamma=c.gamma, train_freq=c.train_freq,
                    gradient_steps=c.gradient_steps, ent_coef=ent_coef, policy_kwargs={"net_arch": list(c.net_arch)},
                    replay_buffer_class=DiscriminatorReplayBuffer, seed=self.seed, device=device)
        model.replay_buffer.attach(self.disc, self.config, self.latent_dim, self.time_limit,
                                   keep_frames=self.disc.augmenting)
        self._model = model
        return model

    def callbacks(self, model: Any) -> list[BaseCallback]:
        return [DiscriminatorRounds(self)]

    def disc_round(self, logger: Any, step: int) -> None:
        """One D round on the replay buffer's windows vs the expert's, then the reward check."""
        agent, frames = self.model_buffer.agent_data()
        stats = self.disc.update(agent, agent_frames=frames)
        self.rounds += 1
        for key in ("loss", "acc_expert", "acc_agent", "grad_penalty"):
            logger.record(f"gaifo/disc_{key}" if key != "grad_penalty" else "gaifo/disc_grad_penalty", stats[key])
        logger.record("gaifo/disc_rounds", self.rounds)
        if self.reward_check is not None:
            numbers = {k: float(v) for k, v in self.reward_check(self.disc).items()}
            for key, value in numbers.items():
                logger.record(f"gaifo/{key}", value)
            self.reward_checks.append({"step": step, **numbers})

    @property
    def model_buffer(self) -> DiscriminatorReplayBuffer:
        return self._model.replay_buffer

    def save_sidecar(self, stem) -> None:
        with atomic_path(stem.with_name(stem.name + ".disc.pt")) as tmp:
            torch.save({"disc": self.disc.state_dict(), "reward_checks": self.reward_checks}, tmp)

    def load_sidecar(self, stem) -> None:
        payload = read_plain(stem.with_name(stem.name + ".disc.pt"), "discriminator",
                             "delete the run folder's final/ to retrain")
        self.disc.load_state_dict(payload["disc"])
        self.reward_checks = list(payload.get("reward_checks") or [])

    def meta(self) -> dict[str, Any]:
        return {"expert_transitions": int(len(self.expert)), "latent_dim": self.latent_dim,
                "disc_rounds": self.rounds, "reward_checks": self.reward_checks,
                "reward_check_final": self.reward_checks[-1] if self.reward_checks else None,
                "reward_check_selected": self.reward_checks[-1] if self.reward_checks else None}


def train_gaifo_sac(config: GaifoSacConfig, train_worlds: Sequence[str], demo_paths: Sequence[Any], encoder: Any,
                    out_dir: str | os.PathLike, seed: int, progress: bool = True, rig: Any = None,
                    reward_check: Callable[[DiscriminatorTrainer], dict] | None = None,
                    **trainer_kwargs: Any) -> TrainedPolicy:
    """Train (or reload) gaifo-sac on ``train_worlds`` from the demonstration videos ``demo_paths``
    (recorded at the policy's resolution, as ``gaifo``'s); returns the final policy on latent obs."""
    from algorithms.gaifo.train import demo_pipeline, expert_data
    from envs.demos import load_demo
    from envs.registry import get_world

    if not demo_paths:
        raise ValueError("gaifo-sac: demo_paths is empty; record one with `python -m envs record-demo`")
    demos = [load_demo(p, resolution=encoder.resolution_px) for p in demo_paths]
    expert, expert_frames = expert_data(demos, encoder, config.disc)
    limits = {config.sac.max_episode_steps or get_world(w).max_episode_steps for w in train_worlds}
    if len(limits) > 1:
        raise ValueError(f"gaifo-sac: worlds {list(train_worlds)} have different time limits {sorted(limits)}; "
                         "set voila.max_episode_steps")
    meta_extra = {"demo_pipeline": [demo_pipeline(d, encoder.resolution_px, getattr(encoder, "render_px", None)) for d in demos],
                  **trainer_kwargs.pop("meta_extra", {})}
    return GaifoSacTrainer(config, train_worlds, expert, encoder, out_dir, seed, rig=rig, expert_frames=expert_frames,
                           time_limit=limits.pop(), reward_check=reward_check, demos=list(demo_paths),
                           progress=progress, meta_extra=meta_extra, **trainer_kwargs).train()
