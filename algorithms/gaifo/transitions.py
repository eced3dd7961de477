"""Motion-aware transitions and DAC absorbing states: what the GAIfO discriminator judges.

State = what the policy sees (``[z_t, z_{t-1}]`` of LatentHistoryWrapper), so a transition
``(s_t, s_{t+1})`` spans three frames ``(z_{t-1}, z_t, z_{t+1})``: a car standing still at the expert's
poses no longer looks like the moving expert (measured on the old two-frame D: 1.007 vs 1.010 reward).
General form: a *window* of ``n_frames`` latents at ``stride`` steps ending at the newest frame,
``(z_{t+1-(n-1)k}, ..., z_{t+1-k}, z_{t+1})``. Before an episode's first frame the window repeats
``z_0``, exactly as the policy's history does at reset.

Absorbing states (Kostrikov et al. 2019, "Discriminator-Actor-Critic", Sec. 4.2): an episode that
*terminates* (crash, off-road) does not stop paying: it continues in an absorbing state ``A`` for ever,
and the discriminator judges the windows that reach into ``A`` like any other. A time-limit or
route-end truncation is not an end of the MDP (SB3 bootstraps it) and gets no absorbing tail. Each
window slot carries a flag (1 = absorbing); the latent of an absorbing slot is 0 (the mean, once
standardised).
"""

from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np


@dataclasses.dataclass
class Transitions:
    """A batch of windows: z float32 [B, n_frames, L]; absorbing bool [B, n_frames] (slot is state A)."""

    z: np.ndarray
    absorbing: np.ndarray

    def __post_init__(self) -> None:
        self.z = np.asarray(self.z, dtype=np.float32)
        self.absorbing = np.asarray(self.absorbing, dtype=bool)
        if self.z.ndim != 3 or self.absorbing.shape != self.z.shape[:2]:
            raise ValueError(f"Transitions: z must be [B, n_frames, L] and absorbing [B, n_frames], got "
                             f"{self.z.shape} and {self.absorbing.shape}")

    def __len__(self) -> int:
        return len(self.z)

    @property
    def n_frames(self) -> int:
        return self.z.shape[1]

    @property
    def latent_dim(self) -> int:
        return self.z.shape[2]

    def __getitem__(self, index) -> Transitions:
        return Transitions(self.z[index], self.absorbing[index])

    @staticmethod
    def concat(parts: list[Transitions]) -> Transitions:
        return Transitions(np.concatenate([p.z for p in parts]), np.concatenate([p.absorbing for p in parts]))


def window_offsets(n_frames: int, stride: int) -> np.ndarray:
    """Steps back from the newest frame of each slot, oldest first: int [n_frames], e.g. [2, 1, 0]."""
    if n_frames < 2 or stride < 1:
        raise ValueError(f"need n_frames >= 2 and stride >= 1, got {n_frames}, {stride}")
    return stride * np.arange(n_frames - 1, -1, -1)


def episode_windows(latents: np.ndarray, n_frames: int = 3, stride: int = 1) -> Transitions:
    """Every transition of one episode/video: latents float [N, L] -> N-1 windows ending at frames 1..N-1.

    Frames before 0 repeat z_0 (the policy's history at reset). Never spans two videos.
    """
    latents = np.asarray(latents, dtype=np.float32)
    if latents.ndim != 2 or latents.shape[0] < 2:
        raise ValueError(f"demonstration latents must be [N>=2, L], got shape {latents.shape}; "
                         "record a demonstration with at least two frames")
    newest = np.arange(1, len(latents))
    index = np.maximum(newest[:, None] - window_offsets(n_frames, stride)[None, :], 0)
    z = latents[index]
    return Transitions(z, np.zeros(z.shape[:2], dtype=bool))


def absorbing_tail(recent: np.ndarray, n_frames: int = 3, stride: int = 1) -> Transitions:
    """The windows after a termination: recent float [M, L] = the episode's last frames (newest last,
    M >= 1; fewer than the window needs repeat the first, as at reset).

    Returns m + 1 windows, m = (n_frames - 1) * stride: window j (1..m) ends j steps into state A and
    mixes real and absorbing slots; the last one is all-absorbing (A -> A, repeated for ever).
    """
    recent = np.asarray(recent, dtype=np.float32)
    offsets = window_offsets(n_frames, stride)
    m = int(offsets[0])
    last = len(recent) - 1
    z = np.zeros((m + 1, n_frames, recent.shape[1]), dtype=np.float32)
    absorbing = np.ones((m + 1, n_frames), dtype=bool)
    for j in range(1, m + 1):
        for s, back in enumerate(offsets):
            step = j - back  # slot's time relative to the terminal frame (<= 0: a real frame)
            if step <= 0:
                z[j - 1, s] = recent[max(last + step, 0)]
                absorbing[j - 1, s] = False
    return Transitions(z, absorbing)


def absorbing_value(tail_rewards: np.ndarray, gamma: float) -> float:
    """Discounted reward of the absorbing tail, seen from the terminal step.

    tail_rewards float [m + 1] (rewards of :func:`absorbing_tail`'s windows; the last is A -> A):
    ``sum_{j=1..m} gamma^j r_j + gamma^(m+1) r_A / (1 - gamma)``.
    """
    if not 0.0 < gamma < 1.0:
        raise ValueError(f"absorbing states need 0 < gamma < 1 (the tail is infinite), got {gamma}")
    r = np.asarray(tail_rewards, dtype=np.float64)
    m = len(r) - 1
    head = sum(gamma ** (j + 1) * r[j] for j in range(m))
    return float(head + gamma ** (m + 1) * r[m] / (1.0 - gamma))


def fixed_length_tail(recent: np.ndarray, remaining_steps: int, n_frames: int = 3, stride: int = 1) -> Transitions:
    """The absorbing windows of a crash padded to the time limit: ``remaining_steps`` = T - t windows.

    recent as in :func:`absorbing_tail`. Window j (1..T-t) ends j steps into state A: the first
    ``(n_frames - 1) * stride`` mix real and absorbing slots, the rest are A -> A (repeated). A crash on
    the time limit's last step (T - t = 0) has no tail.
    """
    if remaining_steps < 0:
        raise ValueError(f"remaining_steps must be >= 0 (time limit minus crash step), got {remaining_steps}; "
                         "check gaifo.max_episode_steps against the world's time limit")
    tail = absorbing_tail(recent, n_frames, stride)
    return tail[np.minimum(np.arange(remaining_steps), len(tail) - 1)]


def fixed_length_value(tail_rewards: np.ndarray, gamma: float) -> float:
    """Discounted reward of a fixed-length tail, seen from the crash step: ``sum_{j=1..n} gamma^j r_j``.

    tail_rewards float [n] (rewards of :func:`fixed_length_tail`'s n = T - t windows); gamma in (0, 1].
    """
    r = np.asarray(tail_rewards, dtype=np.float64)
    return float(np.sum(gamma ** np.arange(1, len(r) + 1) * r))


class WindowHistory:
    """Per-env recent latents of the current episode, to build the window of each new transition.

    Keeps the last ``(n_frames - 1) * stride + 1`` latents; indices before the episode start repeat the
    first latent, as the policy's observation does at reset.
    """

    def __init__(self, n_envs: int, n_frames: int, stride: int):
        self.offsets = window_offsets(n_frames, stride)
        self._span = int(self.offsets[0]) + 1
        self._hist = [deque(maxlen=self._span) for _ in range(n_envs)]
        self._started = [False] * n_envs

    def start(self, env: int, *latents: np.ndarray) -> None:
        """Begin an episode (or a mid-episode resume) with the given latents, oldest first."""
        self._hist[env].clear()
        self._hist[env].extend(np.asarray(z, dtype=np.float32) for z in latents)
        self._started[env] = True

    def started(self, env: int) -> bool:
        return self._started[env]

    def push(self, env: int, z_new: np.ndarray) -> np.ndarray:
        """Append the newest latent; returns the window ending at it, float32 [n_frames, L]."""
        hist = self._hist[env]
        hist.append(np.asarray(z_new, dtype=np.float32))
        # when the deque is not full the episode began less than a window ago: clamp to its first frame
        last = len(hist) - 1
        return np.stack([hist[max(last - int(b), 0)] for b in self.offsets])

    def recent(self, env: int) -> np.ndarray:
        """The kept latents, oldest first: float32 [<= span, L]."""
        return np.stack(list(self._hist[env]))
