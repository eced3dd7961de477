"""Expert-frame retrieval for VOILA: which demonstration frame is closest to the imitator's view.

Karnan et al., ICRA 2022, sec. IV-B: the demonstration's features are extracted once and kept; at the
first frame of an episode the closest expert frame is the one with the most keypoint matches over the
whole demonstration (linear search); afterwards only the next ``window`` (3) frames after the previous
closest are searched, so the index never moves backwards. At the end of the demonstration the window is
clipped; once the last frame is reached it stays there.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
from tqdm import tqdm

from algorithms.voila.detectors import Detector, Features


class NoKeypointsError(ValueError):
    """A demonstration in which the detector finds too few keypoints for the reward to work."""


@dataclasses.dataclass(frozen=True)
class DemoFeatures:
    """Features of every demonstration frame, extracted once.

    features: one :class:`Features` per frame (N frames). keypoint_counts: int [N].
    source: where the frames came from (a file name), for error messages.
    """

    features: tuple[Features, ...]
    keypoint_counts: np.ndarray
    source: str

    def __len__(self) -> int:
        return len(self.features)

    @classmethod
    def extract(
        cls,
        frames: Sequence[np.ndarray] | np.ndarray,
        detector: Detector,
        source: str = "<frames>",
        min_keypoints: int = 10,
        batch_size: int = 16,
        progress: bool = False,
    ) -> DemoFeatures:
        """Detect on frames uint8 [N, H, W, 3]; raise :class:`NoKeypointsError` if no frame has
        ``min_keypoints`` keypoints (the reward would end every episode at once)."""
        n_frames = len(frames)
        if n_frames == 0:
            raise NoKeypointsError(
                f"demonstration {source} has no frames; re-record it (envs.demos.record_demo)"
            )
        features: list[Features] = []
        starts = range(0, n_frames, batch_size)
        for start in tqdm(starts, desc=f"demo features ({detector.name})", disable=not progress, leave=False):
            features.extend(detector.detect_batch(list(frames[start : start + batch_size])))
        counts = np.asarray([len(f) for f in features], dtype=np.int64)
        if counts.max() < min_keypoints:
            raise NoKeypointsError(
                f"demonstration {source}: no frame has >= {min_keypoints} {detector.name} keypoints "
                f"(most: {counts.max()}); the frames look blank or untextured: record it in a textured "
                f"world, raise the reward resolution_px, or use another detector (e.g. xfeat)"
            )
        return cls(tuple(features), counts, source)


_DEMO_CACHE: OrderedDict[tuple, DemoFeatures] = OrderedDict()
_DEMO_CACHE_SIZE = 16


def cached_demo_features(
    frames: np.ndarray, detector: Detector, detector_key: tuple, source: str, min_keypoints: int, **kwargs
) -> DemoFeatures:
    """:meth:`DemoFeatures.extract`, memoised per process on (frame bytes, detector settings).

    Several envs of one run share one demonstration; this keeps extraction to once per process.
    """
    frames = np.ascontiguousarray(frames)
    digest = hashlib.sha1(frames.tobytes()).hexdigest()
    key = (digest, frames.shape, detector_key, min_keypoints)
    if key in _DEMO_CACHE:
        _DEMO_CACHE.move_to_end(key)
        return _DEMO_CACHE[key]
    demo = DemoFeatures.extract(frames, detector, source=source, min_keypoints=min_keypoints, **kwargs)
    _DEMO_CACHE[key] = demo
    while len(_DEMO_CACHE) > _DEMO_CACHE_SIZE:
        _DEMO_CACHE.popitem(last=False)
    return demo


def window_candidates(previous_index: int, n_frames: int, window: int, start: int = 1) -> np.ndarray:
    """Indices searched after ``previous_index``: ``window`` frames from ``previous_index + start``, clipped
    to the demo's end.

    start=1 is the paper's "three next expert observations" (the index must advance every step);
    start=0 also offers the previous frame, so an imitator slower than the demonstrator can be waited for.
    At (or one short of) the last frame the window holds only the last frame, so the index stays there.
    Returns int [<= window].
    """
    if not 0 <= previous_index < n_frames:
        raise IndexError(f"previous_index {previous_index} outside the demonstration's 0..{n_frames - 1}")
    last = n_frames - 1
    if previous_index == last:
        return np.asarray([last], dtype=np.int64)
    first = previous_index + start
    return np.arange(first, min(first + window - 1, last) + 1, dtype=np.int64)


class ExpertRetriever:
    """Match counts of an observation against demonstration frames, and the closest frame by matches."""

    def __init__(self, detector: Detector, demo: DemoFeatures, window: int = 3, window_start: int = 1) -> None:
        if window < 1:
            raise ValueError(f"retrieval window must be >= 1 frame, got {window}; the paper uses 3")
        if window_start not in (0, 1):
            raise ValueError(f"retrieval window_start must be 0 or 1, got {window_start}; the paper uses 1")
        self.detector = detector
        self.demo = demo
        self.window = window
        self.window_start = window_start

    def match_counts(self, observation: Features, indices: Sequence[int] | np.ndarray) -> np.ndarray:
        """Matches of ``observation`` with each demo frame in ``indices`` -> int [len(indices)]."""
        # query side: the demo frames (density's convention, see algorithms.voila.density.count_matches)
        return self.detector.count_matches_many([self.demo.features[i] for i in indices], observation)

    def _best(self, candidates: np.ndarray, counts: np.ndarray) -> int:
        """Most matches; ties -> higher match density (fewer demo keypoints), then the earliest frame.

        Overlapping frames often tie on matches (all of O_t's keypoints are found in a keypoint-richer
        neighbour); the density tie-break (the paper's sec. III criterion) then picks the frame itself.
        """
        n_kp = np.maximum(self.demo.keypoint_counts[candidates], 1)
        order = np.lexsort((candidates, n_kp, -counts))  # last key is primary
        return int(candidates[order[0]])

    def search_all(self, observation: Features) -> tuple[int, np.ndarray]:
        """Linear search over the whole demo: (index with most matches, counts int [N])."""
        candidates = np.arange(len(self.demo))
        counts = self.match_counts(observation, candidates)
        return self._best(candidates, counts), counts

    def search_window(self, observation: Features, previous_index: int) -> tuple[int, dict[int, int]]:
        """Search the next ``window`` frames after ``previous_index``: (closest index, {index: matches}).

        Ties as in :meth:`_best`.
        """
        candidates = window_candidates(previous_index, len(self.demo), self.window, self.window_start)
        counts = self.match_counts(observation, candidates)
        best = self._best(candidates, counts)
        return best, {int(i): int(c) for i, c in zip(candidates, counts, strict=True)}


def reference_match_counts(detector: Detector, demo: DemoFeatures, observation: Features) -> np.ndarray:
    """Matches of ``observation`` with every demo frame, one frame at a time through the detector's
    reference count (``count_matches_reference`` where it has one) -> int [N]: the formulation
    :meth:`ExpertRetriever.search_all` is tested and timed against."""
    count = getattr(detector, "count_matches_reference", detector.count_matches)
    return np.asarray([count(frame, observation) for frame in demo.features], dtype=np.int64)
