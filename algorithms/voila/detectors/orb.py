"""ORB keypoints (OpenCV) with the two-nearest-neighbour ratio test on Hamming distance.

Karnan et al., ICRA 2022, sec. III-B (match density); Rublee et al., ICCV 2011 (ORB). OpenCV's default
ORB (edgeThreshold=patchSize=31) finds almost nothing in a 64 px frame because keypoints closer than
31 px to the border are dropped; 15/15 with a lower FAST threshold keeps it usable at 64 px.
"""

from __future__ import annotations

import cv2
import numpy as np

from algorithms.voila.detectors.base import (
    Detector,
    DetectorError,
    Features,
    check_frame,
    empty_features,
    ratio_test_matches,
    register_detector,
)


@register_detector("orb")
class OrbDetector(Detector):
    """ORB with small patches for low-resolution frames; Hamming 2-NN matching with the ratio test."""

    def __init__(
        self,
        ratio: float = 0.75,
        max_keypoints: int = 500,
        edge_threshold_px: int = 15,
        patch_size_px: int = 15,
        fast_threshold: int = 10,
    ) -> None:
        if not 0.0 < ratio <= 1.0:
            raise DetectorError(f"orb ratio must be in (0, 1], got {ratio}; Lowe's value is 0.75")
        self.ratio = ratio
        self._orb = cv2.ORB_create(
            nfeatures=max_keypoints if max_keypoints > 0 else 500,
            edgeThreshold=edge_threshold_px,
            patchSize=patch_size_px,
            fastThreshold=fast_threshold,
        )
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING)

    def detect(self, frame: np.ndarray) -> Features:
        grey = cv2.cvtColor(check_frame(frame), cv2.COLOR_RGB2GRAY)
        keypoints, descriptors = self._orb.detectAndCompute(grey, None)
        if descriptors is None or not keypoints:
            return empty_features(32, np.uint8)
        xy = np.asarray([kp.pt for kp in keypoints], dtype=np.float32)
        return Features(xy, descriptors)

    def match(self, query: Features, train: Features) -> np.ndarray:
        if len(query) == 0 or len(train) == 0:
            return np.zeros((0, 2), np.int64)
        knn = self._matcher.knnMatch(query.descriptors, train.descriptors, k=2)
        return ratio_test_matches(knn, self.ratio)
