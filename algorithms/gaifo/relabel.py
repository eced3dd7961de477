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
``info["terminal_observation"]`` when the episode ended (the VecEnv has already reset).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from algorithms.gaifo.discriminator import DiscriminatorTrainer


class GaifoRoundCallback(BaseCallback):
    """Discriminator update + reward relabelling + advantage recomputation at each rollout end.

    Also tracks on-policy episode returns under the discriminator reward (``disc_return``) and the env's
    own reward (``env_return``, from Monitor's ``info["episode"]``), and calls ``on_round(self)`` after
    each round (the trainer uses it to keep the best checkpoint).
    """

    def __init__(self, disc: DiscriminatorTrainer, latent_dim: int, on_round=None, verbose: int = 0):
        super().__init__(verbose)
        self.disc = disc
        self.latent_dim = int(latent_dim)
        self.on_round = on_round
        self.round_stats: dict[str, float] = {}
        self.round_disc_returns: list[float] = []
        self.round_env_returns: list[float] = []
        self.round_lengths: list[int] = []
        self._running_disc_return: np.ndarray | None = None

    # -- per step: remember z_{t+1}, the env reward and dones -------------------------------------
    def _on_rollout_start(self) -> None:
        n_steps, n_envs = self.model.n_steps, self.model.n_envs
        self._next_z = np.zeros((n_steps, n_envs, self.latent_dim), dtype=np.float32)
        self._env_rewards = np.zeros((n_steps, n_envs), dtype=np.float32)
        self._dones = np.zeros((n_steps, n_envs), dtype=bool)
        self._step = 0
        self.round_env_returns, self.round_lengths = [], []
        if self._running_disc_return is None:
            self._running_disc_return = np.zeros(n_envs, dtype=np.float64)

    def _on_step(self) -> bool:
        new_obs, dones, infos = self.locals["new_obs"], self.locals["dones"], self.locals["infos"]
        t = self._step
        self._next_z[t] = new_obs[:, : self.latent_dim]
        for i, done in enumerate(dones):
            if done:
                # the VecEnv has reset env i: the true next observation is the terminal one
                self._next_z[t, i] = np.asarray(infos[i]["terminal_observation"])[: self.latent_dim]
                if "episode" in infos[i]:
                    self.round_env_returns.append(float(infos[i]["episode"]["r"]))
                    self.round_lengths.append(int(infos[i]["episode"]["l"]))
        # copied before SB3 adds the truncation bootstrap to this same array in place
        self._env_rewards[t] = np.asarray(self.locals["rewards"], dtype=np.float32)
        self._dones[t] = dones
        self._step += 1
        return True

    # -- per rollout: one GAIfO round ---------------------------------------------------------------
    def _on_rollout_end(self) -> None:
        buffer = self.model.rollout_buffer
        n_steps = self._step
        z_t = buffer.observations[:n_steps, :, : self.latent_dim].reshape(-1, self.latent_dim)
        z_t1 = self._next_z[:n_steps].reshape(-1, self.latent_dim)

        self.round_stats = self.disc.update(z_t, z_t1)
        disc_reward = self.disc.reward(z_t, z_t1).reshape(n_steps, -1)

        bootstrap = buffer.rewards[:n_steps] - self._env_rewards[:n_steps]
        buffer.rewards[:n_steps] = disc_reward + bootstrap
        buffer.compute_returns_and_advantage(last_values=self.locals["values"], dones=self.locals["dones"])

        self.round_disc_returns = []
        for t in range(n_steps):
            self._running_disc_return += disc_reward[t]
            for i in np.flatnonzero(self._dones[t]):
                self.round_disc_returns.append(float(self._running_disc_return[i]))
                self._running_disc_return[i] = 0.0

        log = self.logger.record
        log("gaifo/disc_loss", self.round_stats.get("loss", float("nan")))
        log("gaifo/disc_acc_expert", self.round_stats.get("acc_expert", float("nan")))
        log("gaifo/disc_acc_agent", self.round_stats.get("acc_agent", float("nan")))
        log("gaifo/disc_grad_penalty", self.round_stats.get("grad_penalty", float("nan")))
        log("gaifo/reward_mean", float(disc_reward.mean()))
        if self.round_disc_returns:
            log("gaifo/disc_return_mean", float(np.mean(self.round_disc_returns)))
        if self.round_env_returns:
            log("gaifo/env_return_mean", float(np.mean(self.round_env_returns)))
            log("gaifo/ep_len_mean", float(np.mean(self.round_lengths)))
        if self.on_round is not None:
            self.on_round(self)

    def state_dict(self) -> dict:
        return {"disc": self.disc.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.disc.load_state_dict(state["disc"])
