"""SIFT keypoints (OpenCV) with Lowe's two-nearest-neighbour ratio test, as the VOILA paper matches.

Karnan et al., ICRA 2022, sec. III-B (match density) with Lowe, IJCV 2004 (ratio test, default 0.75).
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


@register_detector("sift")
class SiftDetector(Detector):
    """SIFT on the grey frame; L2 brute-force 2-NN matching with the ratio test."""

    def __init__(self, ratio: float = 0.75, max_keypoints: int = 0, contrast_threshold: float = 0.04) -> None:
        if not 0.0 < ratio <= 1.0:
            raise DetectorError(f"sift ratio must be in (0, 1], got {ratio}; Lowe's value is 0.75")
        self.ratio = ratio
        # nfeatures=0 keeps every keypoint; low-res frames have few, so no cap by default.
        self._sift = cv2.SIFT_create(nfeatures=max_keypoints, contrastThreshold=contrast_threshold)
        self._matcher = cv2.BFMatcher(cv2.NORM_L2)

    def detect(self, frame: np.ndarray) -> Features:
        grey = cv2.cvtColor(check_frame(frame), cv2.COLOR_RGB2GRAY)
        keypoints, descriptors = self._sift.detectAndCompute(grey, None)
        if descriptors is None or not keypoints:
            return empty_features(128, np.float32)
        xy = np.asarray([kp.pt for kp in keypoints], dtype=np.float32)
        return Features(xy, descriptors.astype(np.float32))

    def match(self, query: Features, train: Features) -> np.ndarray:
        if len(query) == 0 or len(train) == 0:
            return np.zeros((0, 2), np.int64)
        knn = self._matcher.knnMatch(query.descriptors, train.descriptors, k=2)
        return ratio_test_matches(knn, self.ratio)
