"""Transition discriminator of GAIfO (Torabi, Warnell & Stone 2019, "Generative Adversarial Imitation
from Observation", Sec. 4; Karnan et al. 2022 use it on the RAE latent, Sec. V).

``D(window) = sigmoid(logit)`` is the probability that a transition came from the demonstration. A
transition is a window of ``n_frames`` latents (default 3: ``(z_{t-1}, z_t, z_{t+1})`` = the policy's
state ``(z_t, z_{t-1})`` and the next one, see :mod:`algorithms.gaifo.transitions`), each slot with an
absorbing-state flag (DAC). Never actions: observation only.

With ``disc_motion_features`` the window enters as its first latent and the differences between its
latents, each standardised on its own scale (on the road the policy crawled, and on the latents' scale one
step's change is a fraction of a standard deviation).

Inputs are standardised by a running mean/std over every expert and agent minibatch D trains on (as
imitation's ``RunningNorm``): raw RAE latents have per-dimension std ~0.12, so without it the gradient
penalty held D's output near constant (mean reward 0.2-0.65 in every run on the road's RAE latents). The
gradient penalty ``(||grad_x logit(x)|| - 1)^2`` (Gulrajani et al. 2017) acts on the *standardised*
input, on random interpolates of expert and agent windows.

Label convention: ``EXPERT_LABEL = 1`` (expert_is_one), ``AGENT_LABEL = 0``; loss: binary cross-entropy on
balanced expert/agent minibatches, optionally with smoothed targets (``disc_label_smoothing``). The imitator's reward is a transform of the logit
(:func:`reward_from_logits`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from algorithms.gaifo.augment import Augmenter, FrameWindows
from algorithms.gaifo.config import REWARD_TRANSFORMS, GaifoConfig
from algorithms.gaifo.transitions import Transitions, episode_windows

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
    """Two-frame transitions of one video: latents float [N, L] -> (z_t [N-1, L], z_{t+1} [N-1, L])."""
    windows = episode_windows(latents, n_frames=2)
    return windows.z[:, 0], windows.z[:, 1]


class RunningNorm(nn.Module):
    """Per-dimension running mean/variance (Chan et al.'s parallel update), stored as tensor buffers.

    Like imitation's ``RunningNorm``: cumulative over every batch passed to :meth:`update`, no momentum.
    """

    def __init__(self, dim: int, eps: float = 1e-5):
        super().__init__()
        self.eps = eps
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("m2", torch.zeros(dim, dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """x: float [B, dim]."""
        x = x.detach().to(torch.float64)
        n_b = float(len(x))
        if n_b == 0:
            return
        mean_b = x.mean(0)
        m2_b = ((x - mean_b) ** 2).sum(0)
        total = self.count + n_b
        delta = mean_b - self.mean
        self.mean += delta * n_b / total
        self.m2 += m2_b + delta**2 * self.count * n_b / total
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if float(self.count) < 2:
            return x
        std = torch.sqrt(self.m2 / self.count + self.eps).to(x.dtype)
        return (x - self.mean.to(x.dtype)) / std


class TransitionDiscriminator(nn.Module):
    """MLP over a window: z float [B, n_frames, L] + absorbing flags [B, n_frames] -> logit float [B]."""

    def __init__(self, latent_dim: int, n_frames: int = 3, hidden: Sequence[int] = (256, 256),
                 spectral_norm: bool = False, normalize: bool = True, motion_features: bool = False):
        super().__init__()
        if latent_dim <= 0:
            raise ValueError(f"latent_dim must be > 0, got {latent_dim}")
        if motion_features and not normalize:
            raise ValueError("gaifo.disc_motion_features needs gaifo.disc_input_norm=true (the differences are "
                             "standardised on their own scale)")
        self.latent_dim, self.n_frames = int(latent_dim), int(n_frames)
        self.norm = RunningNorm(self.latent_dim) if normalize else None
        # frame differences z_{k+1} - z_k get their own statistics: a step's change is a fraction of a latent's
        # spread, so on the latents' scale it is nearly invisible to a gradient-penalised D
        self.delta_norm = RunningNorm(self.latent_dim) if motion_features else None
        layers: list[nn.Module] = []
        width = self.n_frames * (self.latent_dim + 1)
        for size in [*hidden, 1]:
            linear = nn.Linear(width, size)
            layers.append(nn.utils.parametrizations.spectral_norm(linear) if spectral_norm else linear)
            layers.append(nn.LeakyReLU(0.2))
            width = size
        self.net = nn.Sequential(*layers[:-1])  # no activation after the logit layer

    def update_norm(self, z: torch.Tensor, absorbing: torch.Tensor) -> None:
        """Add the real (non-absorbing) latents (and, with motion features, the real frame differences) of a
        batch to the running statistics."""
        if self.norm is not None:
            self.norm.update(z[~absorbing])
        if self.delta_norm is not None:
            real = ~(absorbing[:, 1:] | absorbing[:, :-1])
            self.delta_norm.update((z[:, 1:] - z[:, :-1])[real])

    def real_slots(self, absorbing: torch.Tensor) -> torch.Tensor:
        """1 where a slot of :meth:`features`' latent part carries a real latent, 0 where it is zeroed: float
        [B, n_frames]. Plain: the frame is not absorbing. Motion features: the first frame is not absorbing,
        and a difference touches no absorbing frame."""
        flags = absorbing.to(torch.float32)
        if self.delta_norm is None:
            return 1.0 - flags
        return torch.cat([1.0 - flags[:, :1], 1.0 - torch.maximum(flags[:, 1:], flags[:, :-1])], dim=1)

    def features(self, z: torch.Tensor, absorbing: torch.Tensor) -> torch.Tensor:
        """Standardised, flattened input float [B, n_frames * (L + 1)]; absorbing slots are 0 + flag 1."""
        if z.shape[1:] != (self.n_frames, self.latent_dim):
            raise ValueError(f"discriminator expects windows [B, {self.n_frames}, {self.latent_dim}], got "
                             f"{tuple(z.shape)}; use the policy's encoder and gaifo.disc_frames")
        flags = absorbing.to(z.dtype)
        real = self.real_slots(absorbing).to(z.dtype).unsqueeze(-1)  # [B, n_frames, 1]
        if self.delta_norm is not None:
            # [z_0, z_1 - z_0, ..., z_{n-1} - z_{n-2}]: the same information, with motion on its own scale; a
            # difference touching an absorbing slot is 0 (its flags say so)
            slots = torch.cat([self.norm(z[:, :1]), self.delta_norm(z[:, 1:] - z[:, :-1])], dim=1)
        else:
            slots = self.norm(z) if self.norm is not None else z
        return torch.cat([(slots * real).flatten(1), flags], dim=-1)

    def head(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).squeeze(-1)

    def forward(self, z: torch.Tensor, absorbing: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(z, absorbing))


def _tensors(t: Transitions) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.as_tensor(t.z, dtype=torch.float32), torch.as_tensor(t.absorbing, dtype=torch.bool)


class DiscriminatorTrainer:
    """Owns the discriminator, its Adam optimiser and its minibatch RNG; one ``update`` per GAIfO round.

    Expert transitions are fixed at construction (the encoded demonstration); agent transitions come
    from each PPO rollout.
    """

    def __init__(self, latent_dim: int, expert: Transitions, config: GaifoConfig, seed: int,
                 expert_frames: FrameWindows | None = None, encoder: Any = None):
        """expert_frames / encoder: the frames behind the expert windows and the frozen encoder; needed when
        ``config`` augments D's inputs (``disc_shift_px``, ``disc_brightness``, ``disc_contrast``): each
        minibatch is then encoded from freshly augmented frames, and :meth:`update` needs the agent's frames."""
        self.augmenter = Augmenter.of(config)
        if self.augmenter.active and (expert_frames is None or encoder is None):
            raise ValueError("gaifo.disc_shift_px / disc_brightness / disc_contrast augment D's frames: pass the "
                             "demonstration's frames (expert_frames) and the frozen encoder")
        if expert_frames is not None and len(expert_frames) != len(expert):
            raise ValueError(f"expert_frames has {len(expert_frames)} windows, expert {len(expert)}; build both "
                             "from the same demonstrations")
        self.expert_frames = expert_frames if self.augmenter.active else None
        self.encoder = encoder
        if expert.latent_dim != latent_dim or expert.n_frames != config.disc_frames or len(expert) == 0:
            raise ValueError(f"expert transitions must be [N>0, {config.disc_frames}, {latent_dim}], got "
                             f"{expert.z.shape}; encode the demonstration with the policy's encoder")
        self.config = config
        with torch.random.fork_rng(devices=[]):  # seeded init without touching the global RNG
            torch.manual_seed(seed)
            self.net = TransitionDiscriminator(latent_dim, config.disc_frames, config.disc_net_arch,
                                               config.spectral_norm, normalize=config.disc_input_norm,
                                               motion_features=config.disc_motion_features)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=config.disc_learning_rate)
        self.rng = np.random.default_rng(seed)
        self.expert_z, self.expert_abs = _tensors(expert)

    def _noisy(self, x: torch.Tensor, absorbing: torch.Tensor) -> torch.Tensor:
        """x [B, n_frames * (L + 1)] (:meth:`TransitionDiscriminator.features`) plus instance noise of std
        ``disc_input_noise_std`` on the latents of real slots (:meth:`TransitionDiscriminator.real_slots`);
        flags and zeroed slots stay exact."""
        std = self.config.disc_input_noise_std
        if std == 0:
            return x
        n, width = x.shape[0], self.net.n_frames * self.net.latent_dim
        real = self.net.real_slots(absorbing).to(x.dtype).repeat_interleave(self.net.latent_dim, dim=1)
        noise = torch.as_tensor(self.rng.normal(0.0, std, size=(n, width)), dtype=x.dtype) * real
        return torch.cat([x[:, :width] + noise, x[:, width:]], dim=1)

    def _loss(self, ez: torch.Tensor, ea: torch.Tensor, az: torch.Tensor, aa: torch.Tensor
              ) -> tuple[torch.Tensor, dict[str, float]]:
        ex, ax = self._noisy(self.net.features(ez, ea), ea), self._noisy(self.net.features(az, aa), aa)
        expert_logits, agent_logits = self.net.head(ex), self.net.head(ax)
        eps = self.config.disc_label_smoothing  # targets pulled toward 0.5 by eps: D cannot saturate
        expert_target = EXPERT_LABEL + eps * (AGENT_LABEL - EXPERT_LABEL)
        agent_target = AGENT_LABEL + eps * (EXPERT_LABEL - AGENT_LABEL)
        bce = F.binary_cross_entropy_with_logits(
            expert_logits, torch.full_like(expert_logits, expert_target)
        ) + F.binary_cross_entropy_with_logits(agent_logits, torch.full_like(agent_logits, agent_target))
        loss = bce
        penalty = torch.zeros(())
        if self.config.gradient_penalty > 0:
            n = min(len(ex), len(ax))
            alpha = torch.as_tensor(self.rng.random((n, 1)), dtype=torch.float32)
            mix = (alpha * ex[:n].detach() + (1 - alpha) * ax[:n].detach()).requires_grad_(True)
            (grad,) = torch.autograd.grad(self.net.head(mix).sum(), mix, create_graph=True)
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

    @property
    def augmenting(self) -> bool:
        return self.expert_frames is not None

    def update(self, agent: Transitions, n_updates: int | None = None,
               agent_frames: FrameWindows | None = None) -> dict[str, float]:
        """Run ``n_updates`` (default ``config.disc_updates_per_round``) Adam steps on balanced minibatches.

        agent: the rollout's windows. agent_frames: the frames behind them (row for row), required when D's
        inputs are augmented: then every minibatch's expert and agent windows are encoded from frames
        augmented afresh (:mod:`algorithms.gaifo.augment`). Each minibatch first updates the input
        statistics (expert and agent alike), then the weights. Returns the mean of each statistic over the
        steps (BCE loss, grad_penalty, acc_expert, acc_agent), measured on the minibatches before each step.
        """
        n_updates = self.config.disc_updates_per_round if n_updates is None else n_updates
        if self.augmenting and (agent_frames is None or len(agent_frames) != len(agent)):
            raise ValueError("augmented D inputs: update() needs the agent windows' frames (agent_frames), one "
                             f"window per agent window ({len(agent)}), got "
                             f"{None if agent_frames is None else len(agent_frames)}")
        az_all, aa_all = _tensors(agent)
        batch = self.config.disc_batch_size
        totals: dict[str, float] = {}
        self.net.train()
        for _ in range(n_updates):
            ei_np = self.rng.integers(0, len(self.expert_z), size=batch)
            ai_np = self.rng.integers(0, len(az_all), size=batch)
            ei, ai = torch.as_tensor(ei_np), torch.as_tensor(ai_np)
            if self.augmenting:
                ez, ea = _tensors(self.augmenter.encode(self.encoder, self.expert_frames.rows(ei_np), self.rng))
                az, aa = _tensors(self.augmenter.encode(self.encoder, agent_frames.rows(ai_np), self.rng))
            else:
                ez, ea, az, aa = self.expert_z[ei], self.expert_abs[ei], az_all[ai], aa_all[ai]
            self.net.update_norm(torch.cat([ez, az]), torch.cat([ea, aa]))
            loss, stats = self._loss(ez, ea, az, aa)
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
            for key, value in stats.items():
                totals[key] = totals.get(key, 0.0) + value / n_updates
        return totals

    @torch.no_grad()
    def logits(self, transitions: Transitions) -> np.ndarray:
        """Logits float [B] of a batch of windows."""
        self.net.eval()
        return self.net(*_tensors(transitions)).numpy()

    @torch.no_grad()
    def reward(self, transitions: Transitions) -> np.ndarray:
        """Imitation reward float32 [B] under ``config.reward_transform`` (see :func:`reward_from_logits`)."""
        logits = torch.as_tensor(self.logits(transitions))
        return reward_from_logits(logits, self.config.reward_transform).numpy().astype(np.float32)

    def state_dict(self) -> dict:
        """Everything needed to resume: weights + input statistics (tensors), optimiser moments and the
        minibatch RNG state (a dict of numbers and strings)."""
        return {"net": self.net.state_dict(), "optimizer": self.optimizer.state_dict(),
                "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.net.load_state_dict(state["net"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.rng.bit_generator.state = state["rng"]
