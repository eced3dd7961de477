"""VOILA's keypoint match-density imitation reward.

Karnan et al., "VOILA: Visual-Observation-only Imitation Learning for Autonomous Navigation", ICRA 2022,
eq. (1), sec. III-B and IV-B:

    R(O_t, a_t, O_{t+1}) = F + V - lambda * |a_steer_t|   while alive,   -10 on done,
    F = d(O_{t+1}, O^e_{i_{t+1}}),
    V = gamma * d(O_{t+1}, Ô^e_{i_t}) - d(O_t, Ô^e_{i_t}),   Ô^e_{i_t} = O^e_{i_t + 1},

with d the match density (:mod:`algorithms.voila.density`) and i_t the retrieved expert frame
(:mod:`algorithms.voila.retrieval`: linear search at the first frame, then the next 3 frames).

Retrieval picks the frame with the most matches (the paper's implementation section; its sec. III calls
the same frame "highest match density"). *Done from the reward*: the match count compared with
``min_matches`` (10) is the number of matches between O_{t+1} and the retrieved frame O^e_{i_{t+1}},
i.e. the best count in the search window. That is the paper's "number of keypoint matches": when even
the best candidate ahead has fewer than 10 matches the imitator has lost the demonstration.
At the end of the demonstration Ô^e_{i_t} is clipped to the last frame.
"""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from algorithms.common.reward_api import RewardOutput
from algorithms.voila.density import density_from_counts
from algorithms.voila.detectors import DETECTORS, Detector, Features, make_detector
from algorithms.voila.detectors.base import check_frame
from algorithms.voila.retrieval import DemoFeatures, ExpertRetriever, cached_demo_features
from core.config import Config, require


@dataclasses.dataclass
class VoilaRewardConfig(Config):
    """Constants of VOILA's reward; defaults are the paper's values where it gives one."""

    detector: str = "xfeat"
    """Keypoint detector name from algorithms.voila.detectors (sift | orb | xfeat | a registered one).
    Default xfeat: under camera-height mismatch (road truck->car, hallway human->robot) it kept retrieval
    at 0.89-0.94 where SIFT/ORB fell to 0.43-0.72 (python -m algorithms.voila.diagnose)."""
    resolution_px: int = 128
    """Square resolution [px] the reward detects at; frames of another size are resized to it."""
    ratio: float = 0.75
    """Lowe's ratio-test threshold for the 2-NN matchers (sift, orb); the paper's / Lowe's 0.75."""
    min_cossim: float = 0.82
    """Cosine-similarity floor of XFeat's mutual-NN matcher (rejects non-matches)."""
    mnn_ratio: float = 1.0
    """Lowe's ratio test on top of XFeat's mutual-NN matcher (1 = off, the default; detectors/xfeat.py says why)."""
    max_keypoints: int = 0
    """Keypoint cap per frame; 0 = the detector's own default (sift: all, orb: 500, xfeat: 1024)."""
    window: int = 3
    """Expert frames searched after the previous closest one (paper: the next three)."""
    window_start: int = 1
    """Where that window starts relative to the previous closest frame: 1 = the paper's next three (the
    index advances every step), 0 = the previous frame and the next two (the index may wait). Not the
    paper's method when 0; kept for the diagnostics in the README."""
    min_matches: int = 10
    """Episode ends (done) when matches with the retrieved expert frame drop below this (paper: 10)."""
    action_penalty: float = 0.01
    """lambda: penalty per unit of |steering action| (paper: 0.01)."""
    done_penalty: float = -10.0
    """Reward on a done transition (paper: -10)."""
    gamma: float = 0.99
    """Discount in the V shaping term; keep equal to the RL learner's gamma."""

    def validate(self) -> None:
        require(
            self.detector in DETECTORS,
            f"detector {self.detector!r} unknown; valid: {', '.join(sorted(DETECTORS))}",
        )
        require(
            8 <= self.resolution_px <= 2048, f"resolution_px must be in 8..2048, got {self.resolution_px}"
        )
        require(0.0 < self.ratio <= 1.0, f"ratio must be in (0, 1], got {self.ratio}")
        require(-1.0 <= self.min_cossim < 1.0, f"min_cossim must be in [-1, 1), got {self.min_cossim}")
        require(0.0 < self.mnn_ratio <= 1.0, f"mnn_ratio must be in (0, 1] (1 = off), got {self.mnn_ratio}")
        require(
            self.max_keypoints >= 0, f"max_keypoints must be >= 0 (0 = default), got {self.max_keypoints}"
        )
        require(self.window >= 1, f"window must be >= 1 frame, got {self.window}")
        require(self.window_start in (0, 1), f"window_start must be 0 or 1 (paper: 1), got {self.window_start}")
        require(self.min_matches >= 0, f"min_matches must be >= 0, got {self.min_matches}")
        require(self.action_penalty >= 0.0, f"action_penalty must be >= 0, got {self.action_penalty}")
        require(0.0 < self.gamma <= 1.0, f"gamma must be in (0, 1], got {self.gamma}")


def build_detector(config: VoilaRewardConfig) -> Detector:
    """The configured detector, given only the parameters its constructor accepts."""
    offered: dict[str, Any] = {"ratio": config.ratio, "min_cossim": config.min_cossim, "mnn_ratio": config.mnn_ratio}
    if config.max_keypoints > 0:
        offered["max_keypoints"] = config.max_keypoints
    accepted = inspect.signature(DETECTORS[config.detector]).parameters
    return make_detector(config.detector, **{k: v for k, v in offered.items() if k in accepted})


def _detector_key(config: VoilaRewardConfig) -> tuple:
    return (config.detector, config.resolution_px, config.ratio, config.min_cossim, config.mnn_ratio,
            config.max_keypoints)


def resize_frame(frame: np.ndarray, resolution_px: int) -> np.ndarray:
    """uint8 [H, W, 3] -> uint8 [R, R, 3]; area filter when shrinking (no aliasing), linear when growing."""
    check_frame(frame)
    if frame.shape[0] == resolution_px and frame.shape[1] == resolution_px:
        return frame
    shrinking = frame.shape[0] > resolution_px
    interpolation = cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR
    return cv2.resize(frame, (resolution_px, resolution_px), interpolation=interpolation)


class VoilaReward:
    """:class:`algorithms.common.reward_api.RewardFunction` for VOILA (one demonstration).

    ``demo_frames``: uint8 [N, H, W, 3] expert frames (any size; resized to ``config.resolution_px``).
    Terms reported every step: ``F``, ``V``, ``matches``, ``retrieval_index``, ``steer_penalty``,
    ``lost`` (1.0 when matches < min_matches ended the episode).
    """

    def __init__(
        self,
        demo_frames: np.ndarray,
        config: VoilaRewardConfig | None = None,
        demo_source: str = "<frames>",
        progress: bool = False,
    ) -> None:
        self.config = config or VoilaRewardConfig()
        self.detector = build_detector(self.config)
        frames = np.asarray(demo_frames)
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise ValueError(
                f"demonstration {demo_source}: expected frames uint8 [N, H, W, 3], got {frames.dtype} "
                f"{frames.shape}; load it with envs.demos.load_demo"
            )
        resized = (
            np.stack([resize_frame(f, self.config.resolution_px) for f in frames]) if len(frames) else frames
        )
        self.demo: DemoFeatures = cached_demo_features(
            resized,
            self.detector,
            _detector_key(self.config),
            source=demo_source,
            min_keypoints=self.config.min_matches,
            progress=progress,
        )
        self.retriever = ExpertRetriever(self.detector, self.demo, self.config.window, self.config.window_start)
        self._index: int | None = None
        self._last_frame: np.ndarray | None = None
        self._last_features: Features | None = None
        self._last_counts: dict[int, int] = {}

    @classmethod
    def from_demo_file(
        cls, path: str | Path, config: VoilaRewardConfig | None = None, **kwargs
    ) -> VoilaReward:
        """Load a demonstration video with ``envs.demos.load_demo`` (which raises for bad files)."""
        from envs.demos import load_demo

        config = config or VoilaRewardConfig()
        demo = load_demo(path, resolution=config.resolution_px)
        return cls(demo.frames, config, demo_source=str(path), **kwargs)

    # -- state ------------------------------------------------------------------------------------
    @property
    def index(self) -> int | None:
        """i_t: the demo frame currently closest to the imitator (None before :meth:`reset`)."""
        return self._index

    @property
    def n_demo_frames(self) -> int:
        return len(self.demo)

    def features(self, frame: np.ndarray) -> Features:
        """Detector features of a camera frame at the reward's resolution."""
        return self.detector.detect(resize_frame(frame, self.config.resolution_px))

    def _remember(self, frame: np.ndarray, features: Features, counts: dict[int, int]) -> None:
        self._last_frame = np.array(frame, copy=True)
        self._last_features = features
        self._last_counts = counts

    def _features_of_previous(self, frame_t: np.ndarray) -> tuple[Features, dict[int, int]]:
        """Features (and known match counts) of O_t, reused from the last call when it is the same frame."""
        last = self._last_frame
        if last is not None and last.shape == frame_t.shape and np.array_equal(last, frame_t):
            assert self._last_features is not None
            return self._last_features, self._last_counts
        return self.features(frame_t), {}

    # -- RewardFunction ---------------------------------------------------------------------------
    def reset(self, frame: np.ndarray) -> None:
        """First frame of an episode: linear search over the whole demonstration for i_0."""
        features = self.features(frame)
        index, counts = self.retriever.search_all(features)
        self._index = index
        self._remember(frame, features, {i: int(c) for i, c in enumerate(counts)})

    def step(self, frame_t: np.ndarray, action: np.ndarray, frame_t1: np.ndarray, done: bool) -> RewardOutput:
        """Reward of O_t --a_t--> O_{t+1}; ``done`` is the env's own end (collision, off-road)."""
        if self._index is None:
            raise RuntimeError("VoilaReward.step called before reset(frame); reset it at each episode start")
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.size < 1:
            raise ValueError("VoilaReward.step: action is empty; expected [steer, throttle]")
        cfg = self.config
        i_t = self._index
        last = len(self.demo) - 1
        i_hat = min(i_t + 1, last)  # Ô^e_{i_t}; clipped at the demo's end

        features_t, counts_t = self._features_of_previous(frame_t)
        features_t1 = self.features(frame_t1)
        i_t1, counts_t1 = self.retriever.search_window(features_t1, i_t)
        if i_hat not in counts_t1:  # Ô is always in the window except when clipped at the end
            counts_t1[i_hat] = int(self.retriever.match_counts(features_t1, [i_hat])[0])
        if i_hat not in counts_t:
            counts_t[i_hat] = int(self.retriever.match_counts(features_t, [i_hat])[0])

        n_kp = self.demo.keypoint_counts
        matches = counts_t1[i_t1]
        f_term = density_from_counts(matches, int(n_kp[i_t1]))
        v_term = cfg.gamma * density_from_counts(counts_t1[i_hat], int(n_kp[i_hat])) - density_from_counts(
            counts_t[i_hat], int(n_kp[i_hat])
        )
        steer_penalty = cfg.action_penalty * abs(float(action[0]))
        lost = matches < cfg.min_matches
        reward = cfg.done_penalty if (done or lost) else f_term + v_term - steer_penalty

        self._index = i_t1
        self._remember(frame_t1, features_t1, counts_t1)
        terms = {
            "F": f_term,
            "V": v_term,
            "matches": float(matches),
            "retrieval_index": float(i_t1),
            "steer_penalty": steer_penalty,
            "lost": float(lost),
        }
        return RewardOutput(reward=float(reward), terms=terms, done=bool(lost))
