"""VOILA trainer settings (Karnan et al., ICRA 2022, Sec. IV-C): SAC with 3 x 256 policy and critics.

The reward's constants live in the nested ``reward`` section (``algorithms.voila.reward.VoilaRewardConfig``).
Paper values are the defaults where the paper gives one (100k SAC steps, 3 x 256 nets); the rest are
SB3's SAC defaults.
"""

from __future__ import annotations

import dataclasses

from algorithms.common.wrappers import ACTION_SLOTS
from algorithms.voila.reward import VoilaRewardConfig
from core.config import Config, added_later, require, require_device, require_steps

POLICY_INPUTS = ("latent", "lidar")


@dataclasses.dataclass
class VoilaConfig(Config):
    """SAC learner + VOILA reward for one training run."""

    total_steps: int = 100_000
    """Env steps of SAC training (paper: 100k)."""
    learning_starts: int = 1000
    """Random-action steps before the first gradient step."""
    batch_size: int = 256
    """SAC minibatch size."""
    buffer_size: int = 100_000
    """Replay buffer capacity [transitions]."""
    gamma: float = 0.99
    """Discount; must equal reward.gamma (the V term is shaped with the learner's discount)."""
    learning_rate: float = 3e-4
    """Adam learning rate of actor, critics and entropy coefficient."""
    net_arch: tuple[int, ...] = (256, 256, 256)
    """Hidden layers of the policy and of each critic (paper: 3 x 256)."""
    train_freq: int = 1
    """Env steps between gradient phases."""
    gradient_steps: int = 1
    """Gradient steps per gradient phase."""
    ent_coef: str = "auto"
    """SAC entropy coefficient: "auto" (learned) or a number such as "0.1"."""
    checkpoint_every_steps: int = 10_000
    """Env steps between resumable checkpoints (model, replay buffer, RNG)."""
    max_episode_steps: int | None = None
    """Training episode cap [steps]; None keeps the world's own time limit."""
    policy_input: str = "latent"
    """"latent" (RAE codes [z_t, z_{t-1}, a_{t-1}]) or "lidar" ([scan_t, scan_{t-1}, a_{t-1}])."""
    policy_action: str = added_later("action")
    """The input's last slot: "action" (a_{t-1}, the paper's most recent action: a change of the controls),
    "controls" (the steering and throttle that action left, c_t) or "none"."""
    device: str = "cpu"
    """Torch device of SAC: "cpu" (default), "cuda", "cuda:N" or "auto" (CUDA when present)."""
    reward: VoilaRewardConfig = dataclasses.field(default_factory=VoilaRewardConfig)
    """The keypoint reward's constants (detector, resolution, window, min_matches, lambda, ...)."""

    def validate(self) -> None:
        require_steps("voila.total_steps", self.total_steps)
        require(self.learning_starts >= 0, "voila.learning_starts: must be >= 0")
        require(self.batch_size >= 1, "voila.batch_size: must be >= 1")
        require(self.buffer_size >= self.batch_size, "voila.buffer_size: must be >= batch_size")
        require(0.0 < self.gamma <= 1.0, f"voila.gamma: must be in (0, 1], got {self.gamma}")
        require(self.learning_rate > 0, "voila.learning_rate: must be > 0")
        require(len(self.net_arch) >= 1 and all(n >= 1 for n in self.net_arch), "voila.net_arch: e.g. 256,256,256")
        require(self.train_freq >= 1 and self.gradient_steps >= 1, "voila.train_freq, gradient_steps: must be >= 1")
        if self.ent_coef != "auto" and not self.ent_coef.startswith("auto_"):
            try:
                float(self.ent_coef)
            except ValueError:
                require(False, f"voila.ent_coef: 'auto', 'auto_0.1' or a number, got {self.ent_coef!r}")
        require(self.checkpoint_every_steps >= 1, "voila.checkpoint_every_steps: must be >= 1")
        require(self.max_episode_steps is None or self.max_episode_steps >= 1, "voila.max_episode_steps: >= 1")
        require(self.policy_input in POLICY_INPUTS, f"voila.policy_input: {self.policy_input!r}; choose {POLICY_INPUTS}")
        require(self.policy_action in ACTION_SLOTS, f"voila.policy_action: {self.policy_action!r}; choose {ACTION_SLOTS}")
        require_device("voila.device", self.device)

    def check_consistent(self) -> None:
        """Cross-field checks run by the trainer once every override is applied (so keys can be set one by one)."""
        require(
            abs(self.gamma - self.reward.gamma) < 1e-12,
            f"voila.gamma ({self.gamma}) != voila.reward.gamma ({self.reward.gamma}); set both to the same value",
        )
