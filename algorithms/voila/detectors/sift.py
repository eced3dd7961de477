"""SIFT keypoints (OpenCV) with Lowe's two-nearest-neighbour ratio test, as the VOILA paper matches.

Karnan et al., ICRA 2022, sec. III-B (match density) with Lowe, IJCV 2004 (ratio test, default 0.75).
"""

from __future__ import annotations

import cv2
import numpy as np

from algorithms.voila.detectors.base import OpenCVRatioTestDetector, register_detector


@register_detector("sift")
class SiftDetector(OpenCVRatioTestDetector):
    """SIFT on the grey frame; L2 brute-force 2-NN matching with the ratio test."""

    descriptor_dim = 128
    descriptor_dtype = np.float32

    def __init__(self, ratio: float = 0.75, max_keypoints: int = 0, contrast_threshold: float = 0.04) -> None:
        super().__init__(ratio)
        # nfeatures=0 keeps every keypoint; low-res frames have few, so no cap by default.
        self._feature2d = cv2.SIFT_create(nfeatures=max_keypoints, contrastThreshold=contrast_threshold)
        self._matcher = cv2.BFMatcher(cv2.NORM_L2)
