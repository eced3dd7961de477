"""ORB keypoints (OpenCV) with the two-nearest-neighbour ratio test on Hamming distance.

Karnan et al., ICRA 2022, sec. III-B (match density); Rublee et al., ICCV 2011 (ORB). OpenCV's default
ORB (edgeThreshold=patchSize=31) finds almost nothing in a 64 px frame because keypoints closer than
31 px to the border are dropped; 15/15 with a lower FAST threshold keeps it usable at 64 px.
"""

from __future__ import annotations

import cv2
import numpy as np

from algorithms.voila.detectors.base import OpenCVRatioTestDetector, register_detector


@register_detector("orb")
class OrbDetector(OpenCVRatioTestDetector):
    """ORB with small patches for low-resolution frames; Hamming 2-NN matching with the ratio test."""

    descriptor_dim = 32
    descriptor_dtype = np.uint8

    def __init__(
        self,
        ratio: float = 0.75,
        max_keypoints: int = 500,
        edge_threshold_px: int = 15,
        patch_size_px: int = 15,
        fast_threshold: int = 10,
    ) -> None:
        super().__init__(ratio)
        self._feature2d = cv2.ORB_create(
            nfeatures=max_keypoints if max_keypoints > 0 else 500,
            edgeThreshold=edge_threshold_px,
            patchSize=patch_size_px,
            fastThreshold=fast_threshold,
        )
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
