"""State-transition discriminator of GAIfO (Torabi, Warnell & Stone 2019, "Generative Adversarial
Imitation from Observation", Sec. 4; Karnan et al. 2022 use it on the RAE latent, Sec. V).

``D(z_t, z_{t+1}) = sigmoid(logit)`` is the probability that a transition between two consecutive latents
came from the demonstration. Label convention: ``EXPERT_LABEL = 1`` (expert_is_one), ``AGENT_LABEL = 0``.
Loss: binary cross-entropy on balanced expert/agent minibatches, plus an optional gradient penalty
(Gulrajani et al. 2017: ``(||grad_x logit(x)|| - 1)^2`` on random interpolates of expert and agent pairs).
The imitator's reward is a transform of the logit (see :func:`reward_from_logits`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from algorithms.gaifo.config import REWARD_TRANSFORMS, GaifoConfig

EXPERT_LABEL = 1.0
"""Target of demonstration transitions (expert_is_one): D -> 1 means 'looks like the expert'."""
AGENT_LABEL = 0.0
"""Target of the imitator's own transitions."""


def reward_from_logits(logits: torch.Tensor, transform: str) -> torch.Tensor:
    """Imitation reward from discriminator logits ``l = log D - log(1 - D)``, shape-preserving.

    ``softplus``: -log(1 - D) = softplus(l) > 0; ``logit``: l; ``log_d``: log D = -softplus(-l) < 0.
    All three increase with D, so expert-like transitions always earn more.
    """
    if transform == "softplus":
        return F.softplus(logits)
    if transform == "logit":
        return logits
    if transform == "log_d":
        return -F.softplus(-logits)
    raise ValueError(f"reward_transform {transform!r} unknown; use one of {REWARD_TRANSFORMS}")


def consecutive_pairs(latents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Transitions of one video: latents float [N, L] -> (z_t [N-1, L], z_{t+1} [N-1, L])."""
    latents = np.asarray(latents, dtype=np.float32)
    if latents.ndim != 2 or latents.shape[0] < 2:
        raise ValueError(f"demonstration latents must be [N>=2, L], got shape {latents.shape}; "
                         "record a demonstration with at least two frames")
    return latents[:-1], latents[1:]


class TransitionDiscriminator(nn.Module):
    """MLP over the concatenated pair [z_t, z_{t+1}] (float [B, 2L]) -> logit float [B]."""

    def __init__(self, latent_dim: int, hidden: Sequence[int] = (256, 256), spectral_norm: bool = False):
        super().__init__()
        if latent_dim <= 0:
            raise ValueError(f"latent_dim must be > 0, got {latent_dim}")
        self.latent_dim = int(latent_dim)
        layers: list[nn.Module] = []
        width = 2 * self.latent_dim
        for size in [*hidden, 1]:
            linear = nn.Linear(width, size)
            layers.append(nn.utils.parametrizations.spectral_norm(linear) if spectral_norm else linear)
            layers.append(nn.LeakyReLU(0.2))
            width = size
        self.net = nn.Sequential(*layers[:-1])  # no activation after the logit layer

    def forward(self, z_t: torch.Tensor, z_t1: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([z_t, z_t1], dim=-1)).squeeze(-1)


class DiscriminatorTrainer:
    """Owns the discriminator, its Adam optimiser and its minibatch RNG; one ``update`` per GAIfO round.

    Expert transitions are fixed at construction (the encoded demonstration); agent transitions come
    from each PPO rollout.
    """

    def __init__(self, latent_dim: int, expert_z: np.ndarray, expert_z1: np.ndarray, config: GaifoConfig,
                 seed: int):
        if expert_z.shape != expert_z1.shape or expert_z.shape[1:] != (latent_dim,):
            raise ValueError(f"expert transitions must both be [N, {latent_dim}], got {expert_z.shape} and "
                             f"{expert_z1.shape}; encode the demonstration with the policy's encoder")
        self.config = config
        with torch.random.fork_rng(devices=[]):  # seeded init without touching the global RNG
            torch.manual_seed(seed)
            self.net = TransitionDiscriminator(latent_dim, config.disc_net_arch, config.spectral_norm)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=config.disc_learning_rate)
        self.rng = np.random.default_rng(seed)
        self.expert_z = torch.as_tensor(expert_z, dtype=torch.float32)
        self.expert_z1 = torch.as_tensor(expert_z1, dtype=torch.float32)

    def _loss(self, ez: torch.Tensor, ez1: torch.Tensor, az: torch.Tensor, az1: torch.Tensor
              ) -> tuple[torch.Tensor, dict[str, float]]:
        expert_logits = self.net(ez, ez1)
        agent_logits = self.net(az, az1)
        bce = F.binary_cross_entropy_with_logits(
            expert_logits, torch.full_like(expert_logits, EXPERT_LABEL)
        ) + F.binary_cross_entropy_with_logits(agent_logits, torch.full_like(agent_logits, AGENT_LABEL))
        loss = bce
        penalty = torch.zeros(())
        if self.config.gradient_penalty > 0:
            n = min(len(ez), len(az))
            alpha = torch.as_tensor(self.rng.random((n, 1)), dtype=torch.float32)
            mix = torch.cat([alpha * ez[:n] + (1 - alpha) * az[:n], alpha * ez1[:n] + (1 - alpha) * az1[:n]],
                            dim=-1).requires_grad_(True)
            mix_logits = self.net.net(mix).squeeze(-1)
            (grad,) = torch.autograd.grad(mix_logits.sum(), mix, create_graph=True)
            penalty = ((grad.norm(dim=-1) - 1.0) ** 2).mean()
            loss = bce + self.config.gradient_penalty * penalty
        stats = {
            "loss": float(bce.detach()),
            "grad_penalty": float(penalty.detach()),
            # D > 0.5 <=> logit > 0 <=> classified as expert
            "acc_expert": float((expert_logits.detach() > 0).float().mean()),
            "acc_agent": float((agent_logits.detach() < 0).float().mean()),
        }
        return loss, stats

    def update(self, agent_z: np.ndarray, agent_z1: np.ndarray, n_updates: int | None = None) -> dict[str, float]:
        """Run ``n_updates`` (default ``config.disc_updates_per_round``) Adam steps on balanced minibatches.

        agent_z, agent_z1: float [M, L]. Returns the mean of each statistic over the steps (BCE loss,
        grad_penalty, acc_expert, acc_agent), measured on the minibatches before each step.
        """
        n_updates = self.config.disc_updates_per_round if n_updates is None else n_updates
        az_all = torch.as_tensor(agent_z, dtype=torch.float32)
        az1_all = torch.as_tensor(agent_z1, dtype=torch.float32)
        batch = self.config.disc_batch_size
        totals: dict[str, float] = {}
        self.net.train()
        for _ in range(n_updates):
            ei = torch.as_tensor(self.rng.integers(0, len(self.expert_z), size=batch))
            ai = torch.as_tensor(self.rng.integers(0, len(az_all), size=batch))
            loss, stats = self._loss(self.expert_z[ei], self.expert_z1[ei], az_all[ai], az1_all[ai])
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
            for key, value in stats.items():
                totals[key] = totals.get(key, 0.0) + value / n_updates
        return totals

    @torch.no_grad()
    def logits(self, z_t: np.ndarray, z_t1: np.ndarray) -> np.ndarray:
        """Logits float [B] for transitions z_t, z_t1: float [B, L]."""
        self.net.eval()
        return self.net(torch.as_tensor(z_t, dtype=torch.float32),
                        torch.as_tensor(z_t1, dtype=torch.float32)).numpy()

    @torch.no_grad()
    def reward(self, z_t: np.ndarray, z_t1: np.ndarray) -> np.ndarray:
        """Imitation reward float32 [B] under ``config.reward_transform`` (see :func:`reward_from_logits`)."""
        logits = torch.as_tensor(self.logits(z_t, z_t1))
        return reward_from_logits(logits, self.config.reward_transform).numpy().astype(np.float32)

    def state_dict(self) -> dict:
        """Everything needed to resume: weights, optimiser moments and the minibatch RNG state."""
        return {"net": self.net.state_dict(), "optimizer": self.optimizer.state_dict(),
                "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.net.load_state_dict(state["net"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.rng.bit_generator.state = state["rng"]
