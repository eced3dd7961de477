"""GAIfO configuration (Torabi, Warnell & Stone, "Generative Adversarial Imitation from Observation", 2019).

Budget convention: the paper gives GAIfO ten times VOILA's environment steps (1M PPO steps vs 100k SAC
steps, Karnan et al. 2022, Sec. V). Profiles keep that ratio: the harness sets
``gaifo.total_steps = 10 * voila.total_steps`` in every profile; the default here is the paper's 1M.
"""

from __future__ import annotations

import dataclasses

from algorithms.common.wrappers import ACTION_SLOTS
from core.config import Config, added_later, require, require_device, require_steps

REWARD_TRANSFORMS = ("softplus", "logit", "log_d")
REWARD_SOURCES = ("discriminator", "ground_truth")
ABSORBING_MODES = ("dac", "fixed_length")
"""How a termination's absorbing state is paid and shown to D (only with ``absorbing=True``):

- ``dac``: DAC's infinite tail: one copy of each tail window joins D's agent data; the crash step earns
  the tail's discounted reward for ever (``r_A / (1 - gamma)`` after the mixed windows).
- ``fixed_length``: every episode lasts the time limit T: a crash after
  t steps continues in the absorbing state for the remaining T - t steps. D trains on all T - t tail
  windows (repeated, so D sees absorbing windows in the share a fixed-length episode has), and the crash
  step earns the tail's discounted reward over those T - t steps only."""
"""What PPO is trained on: ``discriminator`` (GAIfO) or ``ground_truth``, the world's own task reward
(road: progress [m] per step), like imitation's ``debug_use_ground_truth``: the same trainer, envs, latent
and checkpoint selection, no discriminator. It tells "PPO cannot learn on this latent" apart from "the
discriminator gives nothing"."""
"""Reward transforms of the discriminator logit ``l = log D - log(1 - D)``, with ``D = P(expert)``:

- ``softplus``: ``-log(1 - D) = softplus(l)`` (GAIL/GAIfO's usual choice; positive, favours survival);
- ``logit``: ``log D - log(1 - D) = l`` (AIRL-style; sign-neutral);
- ``log_d``: ``log D = -softplus(-l)`` (negative; favours ending episodes early).
"""

BEST_BY = ("env_return", "disc_return", "deterministic_return")
"""Which on-policy return picks the evaluated checkpoint (Karnan et al. 2022, Sec. V: "the policy that
achieved maximum on-policy returns during training"):

- ``env_return``: the env's task reward (road: progress along the route [m]) of the episodes that ended in
  one rollout: the paper's rule ("maximum on-policy returns"). Privileged, but it can only favour the
  baseline, so it cannot make VOILA look better than it is.
- ``disc_return``: the discriminator-reward return PPO optimises. Not comparable across rounds: as D
  sharpens, the same behaviour earns less, so it tends to pick early policies (on the stand-in world of
  tests/algorithms/gaifo it chose step ~12k policies with Hausdorff 0.1-1.5 m while the final ones were 0.06-0.11 m).
- ``deterministic_return`` (the default): the same task reward, earned by the *mean* action
  (what the harness evaluates), one episode per training world from fixed spawns after each round
  (:mod:`algorithms.gaifo.selection`). On the road the stochastic on-policy progress kept rising while the
  mean action crawled, so ``env_return`` kept worse policies the longer it trained. Measured, matched
  cameras, training tracks, seeds 0-2 (random 79.4 m): 10k PPO steps 29.5 m (34.4 / 29.9 / 24.3) vs 45.0 m
  with ``env_return``; 40k steps 34.2 m (48.5 / 29.9 / 24.3) vs 58.0 m (results/gaifo-matched-quick/
  deterministic-selection/); but 4 of 6 cells at 40k kept the untrained step-2048 policy (the zero-ish mean
  action is hard to beat on these roads: see the ``straight`` reference). It costs one episode per training
  world per round.
"""


@dataclasses.dataclass
class GaifoConfig(Config):
    """GAIfO: transition discriminator D(z_{t-1}, z_t, z_{t+1}) on frozen RAE latents, PPO on its reward."""

    total_steps: int = 1_000_000
    """Environment steps over all parallel envs (paper: 1M = 10x VOILA's 100k; keep the 10x ratio)."""
    n_envs: int = 4
    """Parallel environments (SB3 VecEnv), cycled over the training worlds."""
    vec_env: str = "dummy"
    """SB3 VecEnv: ``dummy`` (envs stepped in turn in this process) or ``subproc`` (one process each)."""
    n_steps: int = 512
    """PPO rollout length per env; one discriminator round per rollout of ``n_envs * n_steps`` steps."""
    batch_size: int = 256
    """PPO minibatch size (must divide ``n_envs * n_steps``)."""
    n_epochs: int = 10
    """PPO epochs over each rollout."""
    learning_rate: float = 3e-4
    """PPO Adam learning rate."""
    gamma: float = 0.99
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE lambda, also used when advantages are recomputed after relabelling."""
    ent_coef: float = 0.0
    """PPO entropy bonus coefficient."""
    net_arch: tuple[int, ...] = (256, 256, 256)
    """Policy and value MLP hidden sizes (same 3x256 as VOILA's SAC)."""
    policy_action: str = added_later("action")
    """The policy input's last slot, as ``voila.policy_action`` (set both alike: equal representations)."""
    disc_net_arch: tuple[int, ...] = (256, 256)
    """Discriminator MLP hidden sizes over the flattened window (``disc_frames`` latents + flags)."""
    disc_frames: int = 3
    """Latents per discriminator transition. 3 = (s_t, s_{t+1}) with the policy's state s_t = (z_t, z_{t-1}),
    i.e. (z_{t-1}, z_t, z_{t+1}): D sees speed and its change (with 2, a car parked at the
    expert's poses was paid as much as the moving expert). 2 = the original pair (z_t, z_{t+1})."""
    disc_frame_stride: int = 1
    """Steps between the window's latents (k): (z_{t+1-2k}, z_{t+1-k}, z_{t+1}); > 1 sees slower motion."""
    disc_input_norm: bool = True
    """Standardise D's latents by a running mean/std over every expert + agent minibatch (RunningNorm)."""
    disc_motion_features: bool = False
    """D sees the window as (z_first, z_{k+1} - z_k for each later slot), differences standardised by their
    own running mean/std (needs ``disc_input_norm``). The same information as the latents, but a step's change
    (about a third of a latent's std) is on a unit scale, which a gradient-penalised D can weigh: meant for
    a policy that crawls at a third of the expert's pace, as GAIfO's did on the road."""
    absorbing: bool = True
    """DAC absorbing states (Kostrikov et al. 2019): a terminated episode (crash, off-road) continues in an
    absorbing state that D judges, so ending an episode pays what D thinks of it, not a fixed 0. Expert
    demos never terminate, so D learns the absorbing state is the agent's: under ``logit`` a crash then earns
    a negative logit for ever, so crashing at once no longer escapes negative rewards (without absorbing
    states GAIfO's road episodes shrank to 3-13 steps); under ``softplus`` it earns softplus(l_A) / (1 - gamma),
    which pays for crashing unless l_A is very negative (see ``reward_transform``). False: episodes just end
    (GAIL)."""
    absorbing_mode: str = "fixed_length"
    """``fixed_length`` (T - t tail windows) or ``dac`` (infinite tail, one window each); see ABSORBING_MODES.
    fixed_length is the default: matched, quick budget, 3 seeds it gave 46.7 m (55.4 / 63.3 / 21.4) against
    dac's 74.6 m (70.6 / 74.4 / 78.7), crashes 11% vs 83% (results/gaifo-matched-quick/fixed-length/); rerun
    on a retrained quick RAE: 36.3 m (23.2 / 53.5 / 32.1; results/gaifo-matched-quick/default-rerun/)."""
    reward_source: str = "discriminator"
    """``discriminator`` (GAIfO) or ``ground_truth`` (the world's task reward; see REWARD_SOURCES)."""
    disc_updates_per_round: int = 10
    """Discriminator gradient steps after each rollout (rollout-vs-demo minibatches)."""
    disc_learning_rate: float = 3e-4
    """Discriminator Adam learning rate."""
    disc_label_smoothing: float = 0.0
    """Label smoothing eps of D's BCE targets: expert 1 - eps, agent eps (0 = hard labels). With eps > 0 the
    BCE optimum is a logit of +-log((1 - eps) / eps), so D cannot saturate (on the road, at 97% accuracy the
    reward was flat and gave the crawling policy no gradient toward the expert's pace). Measured, seed 0: 0.2
    gave 69.3 m vs the default's 23.2 m (the policy parked; results/gaifo-matched-quick/screens-seed0/)."""
    disc_input_noise_std: float = added_later(0.0)
    """Instance noise: std of Gaussian noise added to D's standardised latent inputs in its updates (not to
    the reward's inputs), expert and agent alike; 0 = none. A D that separates a single demonstration's
    windows from every agent window (on the road: 100% / 93-98% accuracy from the second round) pays every
    agent step about the same; noise on a unit scale blurs that boundary (Sonderby et al. 2017)."""
    disc_shift_px: int = added_later(0)
    """Random shift [px] of the frames behind D's windows, expert and agent alike, before the frozen encoder:
    a fresh draw in -s..s on both axes per window and D minibatch, edge padding (DrQ; PatchAIL pads by 4 px);
    0 = D trains on the unaugmented latents (as before this option existed). The policy's inputs and the
    rewards it is paid are never augmented (:mod:`algorithms.gaifo.augment`)."""
    disc_brightness: float = added_later(0.0)
    """Brightness jitter of D's frames: an offset drawn in +-this fraction of the 0..255 range per window
    (0 = off)."""
    disc_contrast: float = added_later(0.0)
    """Contrast jitter of D's frames: a gain drawn in 1 +- this about each frame's mean per window (0 = off)."""
    n_demos: int = added_later(1)
    """Expert videos per training world (1 = the paper's one demonstration): the harness adds expert runs
    from further spawns of each training track (demo seed + k, no run-up), same camera and resolution."""
    sac_disc_every_steps: int = added_later(250)
    """``gaifo-sac`` only: env steps between discriminator rounds (each ``disc_updates_per_round`` steps on
    replay-buffer windows against expert windows); the first round runs at SAC's ``learning_starts``."""
    disc_batch_size: int = 256
    """Discriminator minibatch size per class (expert and agent each)."""
    gradient_penalty: float = 1.0
    """Weight of the gradient penalty (||grad_x logit(x)|| - 1)^2 on expert/agent interpolates; 0 disables.
    (0 let D saturate and PPO stall on the stand-in world; 1 learned; 10 learned more slowly.)"""
    spectral_norm: bool = False
    """Apply spectral normalisation to every discriminator linear layer."""
    reward_transform: str = "logit"
    """Reward from the logit: ``softplus`` = -log(1 - D), ``logit`` = log D - log(1 - D), ``log_d`` = log D.
    ``logit`` with absorbing states, as DAC pairs them: with ``softplus`` the absorbing state's reward
    softplus(l_A) > 0 is paid for ever, ``/(1 - gamma)`` = 100x, so unless D drives l_A below about -6 a
    crash out-earns a whole episode (measured on the road, quick settings: mean absorbing value 29-54
    against per-step rewards of 0.15-0.24; episodes shrank to 11-24 steps)."""
    best_by: str = "deterministic_return"
    """Return that selects the evaluated checkpoint: ``env_return`` (task reward), ``disc_return`` or
    ``deterministic_return`` (see BEST_BY)."""
    max_episode_steps: int | None = None
    """Training episode cap [steps]; None keeps the world's own time limit."""
    checkpoint_every_steps: int = 50_000
    """Save a resumable checkpoint (PPO + discriminator + bookkeeping) every this many env steps."""
    device: str = "cpu"
    """Torch device of PPO: "cpu" (default), "cuda", "cuda:N" or "auto"; the discriminator stays on the CPU."""

    def validate(self) -> None:
        require_steps("gaifo.total_steps", self.total_steps)
        for name in ("total_steps", "n_envs", "n_steps", "batch_size", "n_epochs", "disc_batch_size",
                     "checkpoint_every_steps"):
            require(getattr(self, name) > 0, f"gaifo.{name} must be > 0, got {getattr(self, name)}")
        require(self.disc_updates_per_round >= 0,
                f"gaifo.disc_updates_per_round must be >= 0, got {self.disc_updates_per_round}")
        require(self.learning_rate > 0 and self.disc_learning_rate > 0,
                "gaifo.learning_rate and gaifo.disc_learning_rate must be > 0")
        require(0.0 < self.gamma <= 1.0, f"gaifo.gamma must be in (0, 1], got {self.gamma}")
        require(0.0 <= self.gae_lambda <= 1.0, f"gaifo.gae_lambda must be in [0, 1], got {self.gae_lambda}")
        require(0.0 <= self.disc_label_smoothing < 0.5,
                f"gaifo.disc_label_smoothing must be in [0, 0.5), got {self.disc_label_smoothing}")
        require(self.disc_shift_px >= 0, f"gaifo.disc_shift_px must be >= 0, got {self.disc_shift_px}")
        require(0.0 <= self.disc_brightness < 1.0 and 0.0 <= self.disc_contrast < 1.0,
                "gaifo.disc_brightness and gaifo.disc_contrast must be in [0, 1)")
        require(self.n_demos >= 1, f"gaifo.n_demos must be >= 1, got {self.n_demos}")
        require(self.sac_disc_every_steps >= 1,
                f"gaifo.sac_disc_every_steps must be >= 1, got {self.sac_disc_every_steps}")
        require(self.disc_input_noise_std >= 0,
                f"gaifo.disc_input_noise_std must be >= 0, got {self.disc_input_noise_std}")
        require(self.gradient_penalty >= 0, f"gaifo.gradient_penalty must be >= 0, got {self.gradient_penalty}")
        require(len(self.net_arch) > 0 and all(h > 0 for h in self.net_arch),
                f"gaifo.net_arch must be positive layer sizes, got {self.net_arch}")
        require(len(self.disc_net_arch) > 0 and all(h > 0 for h in self.disc_net_arch),
                f"gaifo.disc_net_arch must be positive layer sizes, got {self.disc_net_arch}")
        require(self.reward_transform in REWARD_TRANSFORMS,
                f"gaifo.reward_transform {self.reward_transform!r} unknown; use one of {REWARD_TRANSFORMS}")
        require(self.max_episode_steps is None or self.max_episode_steps >= 1,
                f"gaifo.max_episode_steps must be None or >= 1, got {self.max_episode_steps}")
        require(self.vec_env in ("dummy", "subproc"),
                f"gaifo.vec_env {self.vec_env!r} unknown; use 'dummy' or 'subproc'")
        require(self.policy_action in ACTION_SLOTS,
                f"gaifo.policy_action: {self.policy_action!r}; choose {ACTION_SLOTS}")
        require(self.disc_frames >= 2, f"gaifo.disc_frames must be >= 2, got {self.disc_frames}")
        require(self.disc_frame_stride >= 1, f"gaifo.disc_frame_stride must be >= 1, got {self.disc_frame_stride}")
        require(self.reward_source in REWARD_SOURCES,
                f"gaifo.reward_source {self.reward_source!r} unknown; use one of {REWARD_SOURCES}")
        require(not self.absorbing or self.absorbing_mode == "fixed_length" or self.gamma < 1.0,
                "gaifo.absorbing needs gamma < 1 (the absorbing tail is infinite); set gamma=0.99 or absorbing=false")
        require(self.absorbing_mode in ABSORBING_MODES,
                f"gaifo.absorbing_mode {self.absorbing_mode!r} unknown; use one of {ABSORBING_MODES}")
        require_device("gaifo.device", self.device)
        require(not self.disc_motion_features or self.disc_input_norm,
                "gaifo.disc_motion_features needs gaifo.disc_input_norm=true (differences are standardised)")
        require(self.best_by in BEST_BY, f"gaifo.best_by {self.best_by!r} unknown; use one of {BEST_BY}")
        rollout = self.n_envs * self.n_steps
        require(rollout % self.batch_size == 0,
                f"gaifo.batch_size ({self.batch_size}) must divide n_envs * n_steps ({rollout})")
