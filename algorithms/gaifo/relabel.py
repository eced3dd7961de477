"""One GAIfO round per PPO rollout, as an SB3 callback (Torabi et al. 2019, Algorithm 1).

Round: PPO collects a rollout -> the discriminator takes ``disc_updates_per_round`` steps on rollout vs
demonstration transitions -> every reward in the rollout buffer is replaced by the *updated*
discriminator's reward -> returns and GAE advantages are recomputed -> PPO updates.

Why recompute: in SB3 2.9.2 ``OnPolicyAlgorithm.collect_rollouts`` calls
``rollout_buffer.compute_returns_and_advantage`` BEFORE ``callback.on_rollout_end()``, so relabelled
rewards alone would never reach the PPO loss. SB3 also adds ``gamma * V(terminal_obs)`` to the reward of
time-limit truncations; that bootstrap is kept (buffer reward minus the env reward seen in ``on_step``).

Transitions: the policy observation is ``[z_t, z_{t-1}, a_{t-1}]`` (LatentHistoryWrapper), so
``z_t = obs[:L]``; ``z_{t+1}`` is read in ``on_step`` from the next observation, or from
``info["terminal_observation"]`` when the episode ended (the VecEnv has already reset). A per-env
:class:`~algorithms.gaifo.transitions.WindowHistory` turns each new latent into the window D judges
(default ``(z_{t-1}, z_t, z_{t+1})``). After a resume the first window of a running episode is rebuilt
from its observation (exact for stride 1).

Absorbing states (``config.absorbing``, DAC): at a *termination* (not a truncation) the terminal step's
reward also gets the discounted value of the absorbing tail, and the tail's windows join the agent data D
trains on. ``absorbing_mode="dac"``: the infinite tail, one copy of each window; ``"fixed_length"``: the
episode is padded to its time limit T, so a crash after t steps (Monitor's episode length) adds T - t
windows and pays the discounted sum over those T - t steps. Ground truth (``config.reward_source="ground_truth"``): no D update, no relabelling; PPO keeps
the env's reward (SB3 already computed its advantages).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from algorithms.gaifo.augment import FrameWindows, tail_frame_windows
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.discriminator import DiscriminatorTrainer
from algorithms.gaifo.transitions import (
    Transitions,
    WindowHistory,
    absorbing_tail,
    absorbing_value,
    fixed_length_tail,
    fixed_length_value,
    window_offsets,
)


class GaifoRoundCallback(BaseCallback):
    """Discriminator update + reward relabelling + advantage recomputation at each rollout end.

    Also tracks on-policy episode returns under the discriminator reward (``disc_return``) and the env's
    own reward (``env_return``, from Monitor's ``info["episode"]``), and calls ``on_round(self)`` after
    each round (the trainer uses it to keep the best checkpoint).
    """

    def __init__(self, disc: DiscriminatorTrainer | None, latent_dim: int, on_round=None, verbose: int = 0,
                 time_limits: list[int] | None = None, config: GaifoConfig | None = None):
        """time_limits: each env's episode time limit T [steps]; required for ``absorbing_mode="fixed_length"``.
        disc None: PPO on the world's own reward (``reward_source="ground_truth"``, then ``config`` is given)."""
        super().__init__(verbose)
        if disc is None and (config is None or config.reward_source != "ground_truth"):
            raise ValueError("GaifoRoundCallback: a discriminator is needed unless gaifo.reward_source=ground_truth")
        self.disc = disc
        self.config = disc.config if disc is not None else config
        self.fixed_length = self.config.absorbing and self.config.absorbing_mode == "fixed_length"
        if self.fixed_length and time_limits is None:
            raise ValueError("gaifo.absorbing_mode=fixed_length needs each env's time limit; pass time_limits "
                             "(or set gaifo.max_episode_steps)")
        self.time_limits = None if time_limits is None else [int(t) for t in time_limits]
        self.latent_dim = int(latent_dim)
        self.on_round = on_round
        self.round_stats: dict[str, float] = {}
        self.round_disc_returns: list[float] = []
        self.round_env_returns: list[float] = []
        self.round_lengths: list[int] = []
        self._running_disc_return: np.ndarray | None = None
        self._history: WindowHistory | None = None

    @property
    def ground_truth(self) -> bool:
        return self.config.reward_source == "ground_truth"

    # -- per step: remember the window ending at z_{t+1}, the env reward and how the step ended ------
    def _on_rollout_start(self) -> None:
        n_steps, n_envs, L = self.model.n_steps, self.model.n_envs, self.latent_dim
        self._next_z = np.zeros((n_steps, n_envs, L), dtype=np.float32)
        self._windows = np.zeros((n_steps, n_envs, self.config.disc_frames, L), dtype=np.float32)
        self._tails: dict[tuple[int, int], Transitions] = {}  # (step, env) of a termination -> its tail
        # augmented D inputs: the frames behind each window (info["policy_frames"]) and each tail's
        self._window_frames: np.ndarray | None = None
        self._tail_frames: dict[tuple[int, int], FrameWindows] = {}
        self._env_rewards = np.zeros((n_steps, n_envs), dtype=np.float32)
        self._dones = np.zeros((n_steps, n_envs), dtype=bool)
        self._step = 0
        self.round_env_returns, self.round_lengths = [], []
        if self._running_disc_return is None:
            self._running_disc_return = np.zeros(n_envs, dtype=np.float64)
        if self._history is None:
            self._history = WindowHistory(n_envs, self.config.disc_frames, self.config.disc_frame_stride)
            last_obs = np.asarray(self.model._last_obs)
            for i in range(n_envs):  # [z_{t-1}, z_t] of the running episode (equal right after a reset)
                self._history.start(i, last_obs[i, L : 2 * L], last_obs[i, :L])

    def _on_step(self) -> bool:
        new_obs, dones, infos = self.locals["new_obs"], self.locals["dones"], self.locals["infos"]
        t, L = self._step, self.latent_dim
        for i, done in enumerate(dones):
            # the VecEnv has reset env i when done: the true next observation is the terminal one
            z_next = np.asarray(infos[i]["terminal_observation"])[:L] if done else new_obs[i, :L]
            self._next_z[t, i] = z_next
            self._windows[t, i] = self._history.push(i, z_next)
            frames = self._frames_of(infos[i], t, i)
            if done:
                terminated = not infos[i].get("TimeLimit.truncated", False)
                if terminated and self.config.absorbing and not self.ground_truth:
                    n, stride = self.config.disc_frames, self.config.disc_frame_stride
                    if self.fixed_length:
                        if "episode" not in infos[i]:
                            raise ValueError("gaifo.absorbing_mode=fixed_length needs Monitor's episode "
                                             "length in info['episode']; wrap each env in Monitor")
                        remaining = self.time_limits[i] - int(infos[i]["episode"]["l"])
                        self._tails[(t, i)] = fixed_length_tail(self._history.recent(i), remaining, n, stride)
                    else:
                        remaining = None
                        self._tails[(t, i)] = absorbing_tail(self._history.recent(i), n, stride)
                    if frames is not None:
                        self._tail_frames[(t, i)] = tail_frame_windows(frames, remaining, n, stride)
                self._history.start(i, new_obs[i, :L])  # the next episode's z_0
                if "episode" in infos[i]:
                    self.round_env_returns.append(float(infos[i]["episode"]["r"]))
                    self.round_lengths.append(int(infos[i]["episode"]["l"]))
        # copied before SB3 adds the truncation bootstrap to this same array in place
        self._env_rewards[t] = np.asarray(self.locals["rewards"], dtype=np.float32)
        self._dones[t] = dones
        self._step += 1
        return True

    def _frames_of(self, info: dict, t: int, i: int) -> np.ndarray | None:
        """The frames behind this step's window (augmented D only): stored at [t, i]; returns the episode's
        last ``span`` frames (for a termination's tail), or None when D is not augmented."""
        if self.disc is None or not self.disc.augmenting:
            return None
        if "policy_frames" not in info:
            raise ValueError("augmented D inputs need the frames behind the policy's latents: build the envs "
                             "with PolicyEnvs(frame_window=...) (info['policy_frames'])")
        recent = np.asarray(info["policy_frames"])
        offsets = window_offsets(self.config.disc_frames, self.config.disc_frame_stride)
        if self._window_frames is None:
            n_steps, n_envs = self.model.n_steps, self.model.n_envs
            self._window_frames = np.zeros((n_steps, n_envs, len(offsets), *recent.shape[1:]), dtype=np.uint8)
        self._window_frames[t, i] = recent[len(recent) - 1 - offsets]
        return recent

    def rollout_frames(self, tails: list[tuple[int, int]]) -> FrameWindows:
        """The frames behind :meth:`rollout_transitions` (step-major), then those of each tail in ``tails``."""
        n = self._step
        wf = self._window_frames[:n]
        steps = FrameWindows.of_windows(wf.reshape(-1, *wf.shape[2:]))
        return FrameWindows.concat([steps, *[self._tail_frames[key] for key in tails]])

    def rollout_transitions(self) -> Transitions:
        """This rollout's windows, step-major: [n_steps * n_envs, n_frames, L] (no absorbing slots)."""
        n = self._step
        z = self._windows[:n].reshape(-1, *self._windows.shape[2:])
        return Transitions(z, np.zeros(z.shape[:2], dtype=bool))

    # -- per rollout: one GAIfO round ---------------------------------------------------------------
    def _on_rollout_end(self) -> None:
        if self.ground_truth:
            rewards = self._env_rewards[: self._step]
            self._log_round(rewards, float(rewards.mean()), ground_truth=True)
            return
        buffer = self.model.rollout_buffer
        n_steps = self._step
        steps = self.rollout_transitions()
        tails = list(self._tails.items())
        agent = Transitions.concat([steps, *[tail for _, tail in tails]]) if tails else steps

        agent_frames = self.rollout_frames([key for key, _ in tails]) if self.disc.augmenting else None
        self.round_stats = self.disc.update(agent, agent_frames=agent_frames)
        self.round_stats["absorbing_windows"] = float(len(agent) - len(steps))
        disc_reward = self.disc.reward(steps).reshape(n_steps, -1)
        step_reward_mean = float(disc_reward.mean())  # before the absorbing tails are added
        self.round_stats["absorbing_value"] = float("nan")
        values = []
        for (t, i), tail in tails:  # a termination pays the absorbing tail's discounted reward
            if self.fixed_length:
                value = fixed_length_value(self.disc.reward(tail), self.config.gamma) if len(tail) else 0.0
            else:
                value = absorbing_value(self.disc.reward(tail), self.config.gamma)
            disc_reward[t, i] += value
            values.append(value)
        if values:
            self.round_stats["absorbing_value"] = float(np.mean(values))

        bootstrap = buffer.rewards[:n_steps] - self._env_rewards[:n_steps]
        buffer.rewards[:n_steps] = disc_reward + bootstrap
        buffer.compute_returns_and_advantage(last_values=self.locals["values"], dones=self.locals["dones"])
        self._log_round(disc_reward, step_reward_mean)

    def _log_round(self, rewards: np.ndarray, step_reward_mean: float, ground_truth: bool = False) -> None:
        """Episode returns under the reward PPO trained on this round, then the round's log lines."""
        self.round_disc_returns = []
        for t in range(len(rewards)):
            self._running_disc_return += rewards[t]
            for i in np.flatnonzero(self._dones[t]):
                self.round_disc_returns.append(float(self._running_disc_return[i]))
                self._running_disc_return[i] = 0.0

        log = self.logger.record
        if not ground_truth:
            log("gaifo/disc_loss", self.round_stats.get("loss", float("nan")))
            log("gaifo/disc_acc_expert", self.round_stats.get("acc_expert", float("nan")))
            log("gaifo/disc_acc_agent", self.round_stats.get("acc_agent", float("nan")))
            log("gaifo/disc_grad_penalty", self.round_stats.get("grad_penalty", float("nan")))
            log("gaifo/absorbing_value", self.round_stats.get("absorbing_value", float("nan")))
            log("gaifo/terminations", len(self._tails))
            log("gaifo/absorbing_windows", self.round_stats.get("absorbing_windows", 0.0))
        log("gaifo/reward_mean", step_reward_mean)
        if self.round_disc_returns:
            log("gaifo/disc_return_mean", float(np.mean(self.round_disc_returns)))
            log("returns/imitation_return", float(np.mean(self.round_disc_returns)))  # the name every learner logs
        if self.round_env_returns:
            log("gaifo/env_return_mean", float(np.mean(self.round_env_returns)))
            log("returns/env_return", float(np.mean(self.round_env_returns)))
            log("gaifo/ep_len_mean", float(np.mean(self.round_lengths)))
        if self.on_round is not None:
            self.on_round(self)
