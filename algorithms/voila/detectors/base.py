"""Keypoint detector interface and registry for VOILA's match-density reward.

Karnan et al., ICRA 2022, sec. IV-B: keypoints and descriptors are extracted from every frame; the reward
counts matches between two frames. The paper uses SuperPoint; here a detector is anything that turns an
RGB frame into keypoints + descriptors and can count *genuine* matches between two feature sets (its
matcher must reject non-matches: a ratio test or a similarity threshold, else unrelated frames score a
high density floor).

Adding a detector is one file in this package::

    @register_detector("mine")
    class MyDetector(Detector):
        def detect(self, frame): ...
        def match(self, query, train): ...

Every module in ``algorithms.voila.detectors`` is imported on package import, so the decorator runs.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import cv2
import numpy as np


class DetectorError(ValueError):
    """Unknown detector name or bad detector input; the message names the fix."""


@dataclasses.dataclass(frozen=True)
class Features:
    """Keypoints of one frame.

    keypoints_xy: float32 [K, 2] pixel coordinates (x, y) in the frame given to ``detect``.
    descriptors: [K, D] (uint8 for binary descriptors, float32 otherwise); K may be 0.
    """

    keypoints_xy: np.ndarray
    descriptors: np.ndarray

    def __len__(self) -> int:
        return int(self.keypoints_xy.shape[0])


class Detector(abc.ABC):
    """Detect keypoints in an RGB frame and count matches between two frames' features."""

    name: str = ""

    @abc.abstractmethod
    def detect(self, frame: np.ndarray) -> Features:
        """Features of one frame, uint8 [H, W, 3] RGB."""

    def detect_batch(self, frames: Sequence[np.ndarray]) -> list[Features]:
        """Features of several frames (uint8 [N, H, W, 3]); detectors with batched inference override."""
        return [self.detect(frame) for frame in frames]

    @abc.abstractmethod
    def match(self, query: Features, train: Features) -> np.ndarray:
        """Accepted matches as int [M, 2] rows ``(query_index, train_index)``.

        Each query keypoint appears at most once, so ``M <= len(query)``.
        """

    def count_matches(self, query: Features, train: Features) -> int:
        """Number of accepted matches (what the reward uses)."""
        if len(query) == 0 or len(train) == 0:
            return 0
        return int(self.match(query, train).shape[0])

    def count_matches_many(self, queries: Sequence[Features], train: Features) -> np.ndarray:
        """``count_matches(q, train)`` for each q -> int64 [len(queries)]: one observation against many
        frames (retrieval); detectors that can share work across the queries override it."""
        return np.asarray([self.count_matches(query, train) for query in queries], dtype=np.int64)


DETECTORS: dict[str, Callable[..., Detector]] = {}


def register_detector(name: str) -> Callable[[type[Detector]], type[Detector]]:
    """Class decorator: make ``make_detector(name, ...)`` build this detector."""

    def decorate(cls: type[Detector]) -> type[Detector]:
        if name in DETECTORS and DETECTORS[name] is not cls:
            raise DetectorError(
                f"detector {name!r} is registered twice; pick another name for {cls.__name__}"
            )
        cls.name = name
        DETECTORS[name] = cls
        return cls

    return decorate


def make_detector(name: str, **params: Any) -> Detector:
    """Build the registered detector ``name`` with its keyword parameters."""
    if name not in DETECTORS:
        raise DetectorError(f"unknown detector {name!r}; valid detectors: {', '.join(sorted(DETECTORS))}")
    return DETECTORS[name](**params)


def check_frame(frame: np.ndarray) -> np.ndarray:
    """Return ``frame`` if it is uint8 [H, W, 3]; else raise a one-line error saying what is expected."""
    if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        got = f"{type(frame).__name__} {getattr(frame, 'shape', '')} {getattr(frame, 'dtype', '')}"
        raise DetectorError(f"expected an RGB frame uint8 [H, W, 3], got {got}; convert it before the reward")
    return frame


def ratio_test_matches(knn: Sequence[Sequence[Any]], ratio: float) -> np.ndarray:
    """Lowe's ratio test on OpenCV ``knnMatch(k=2)`` output -> int [M, 2] (query, train) rows.

    A query keypoint with a single candidate (train set of one) is accepted: nothing contradicts it.
    """
    rows = [
        (pair[0].queryIdx, pair[0].trainIdx)
        for pair in knn
        if len(pair) == 1 or (len(pair) >= 2 and pair[0].distance < ratio * pair[1].distance)
    ]
    return np.asarray(rows, dtype=np.int64).reshape(-1, 2)


def empty_features(descriptor_dim: int, dtype: Any) -> Features:
    return Features(np.zeros((0, 2), np.float32), np.zeros((0, descriptor_dim), dtype))


class OpenCVRatioTestDetector(Detector):
    """Shared body of the OpenCV detectors: detect on the grey frame, brute-force 2-NN + Lowe's ratio test.

    A subclass builds ``self._feature2d`` (e.g. ``cv2.SIFT_create()``) and ``self._matcher`` and sets
    ``descriptor_dim`` / ``descriptor_dtype``; ``ratio`` is checked here so every such detector says the same.
    """

    name = "opencv"
    descriptor_dim = 0
    descriptor_dtype: Any = np.float32

    def __init__(self, ratio: float) -> None:
        if not 0.0 < ratio <= 1.0:
            raise DetectorError(f"{self.name} ratio must be in (0, 1], got {ratio}; Lowe's value is 0.75")
        self.ratio = ratio

    def detect(self, frame: np.ndarray) -> Features:
        grey = cv2.cvtColor(check_frame(frame), cv2.COLOR_RGB2GRAY)
        keypoints, descriptors = self._feature2d.detectAndCompute(grey, None)
        if descriptors is None or not keypoints:
            return empty_features(self.descriptor_dim, self.descriptor_dtype)
        xy = np.asarray([kp.pt for kp in keypoints], dtype=np.float32)
        return Features(xy, descriptors.astype(self.descriptor_dtype, copy=False))

    def match(self, query: Features, train: Features) -> np.ndarray:
        if len(query) == 0 or len(train) == 0:
            return np.zeros((0, 2), np.int64)
        knn = self._matcher.knnMatch(query.descriptors, train.descriptors, k=2)
        return ratio_test_matches(knn, self.ratio)
