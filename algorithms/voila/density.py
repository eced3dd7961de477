"""Match density d(O1, O2), the quantity VOILA's reward is built from.

Karnan et al., ICRA 2022, sec. III-B: d(O1, O2) = (keypoint matches between O1 and O2) / (keypoints
detected in O2), in [0, 1]. Matches are counted with O2's keypoints as the query side, so each O2
keypoint is matched at most once and the ratio cannot exceed 1 (with the ratio test several O1 keypoints
could otherwise pick the same O2 keypoint).
"""

from __future__ import annotations

from algorithms.voila.detectors import Detector, Features


def density_from_counts(n_matches: int, n_reference_keypoints: int) -> float:
    """matches / keypoints in O2; 0 when O2 has no keypoints (the paper assumes it always has some)."""
    if n_reference_keypoints <= 0:
        return 0.0
    return float(n_matches) / float(n_reference_keypoints)


def count_matches(detector: Detector, observation: Features, reference: Features) -> int:
    """Accepted matches between O1 = ``observation`` and O2 = ``reference`` (query side: O2)."""
    return detector.count_matches(reference, observation)


def match_density(detector: Detector, observation: Features, reference: Features) -> float:
    """d(O1 = observation, O2 = reference) in [0, 1]."""
    return density_from_counts(count_matches(detector, observation, reference), len(reference))
