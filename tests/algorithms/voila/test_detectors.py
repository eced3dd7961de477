import numpy as np
import pytest

from algorithms.voila.density import density_from_counts, match_density
from algorithms.voila.detectors import DETECTORS, DetectorError, Features, make_detector, register_detector
from algorithms.voila.detectors.base import Detector, ratio_test_matches
from tests.algorithms.voila.synthetic import sliding_frames, textured_strip

NAMES = ["sift", "orb", "xfeat"]


@pytest.fixture(scope="module")
def frames():
    strip = textured_strip(seed=1)
    other = textured_strip(seed=99)
    own = sliding_frames(strip, 3, step_px=6, size_px=128)
    unrelated = sliding_frames(other, 1, step_px=6, size_px=128, start_px=600)
    return own, unrelated[0]


@pytest.fixture(scope="module", params=NAMES)
def detector(request):
    return make_detector(request.param)


def test_registry_has_the_three_detectors():
    assert set(NAMES) <= set(DETECTORS)


def test_unknown_detector_error_lists_valid_names():
    with pytest.raises(DetectorError, match="valid detectors: .*sift"):
        make_detector("superpoint")


def test_bad_frame_is_a_clear_error(detector):
    with pytest.raises(DetectorError, match=r"uint8 \[H, W, 3\]"):
        detector.detect(np.zeros((64, 64), np.float32))


def test_self_density_is_one_and_unrelated_is_low(detector, frames):
    own, unrelated = frames
    f0 = detector.detect(own[0])
    assert len(f0) >= 20
    assert match_density(detector, f0, f0) == pytest.approx(1.0)
    shifted = match_density(detector, detector.detect(own[1]), f0)
    far = match_density(detector, detector.detect(unrelated), f0)
    assert 0.0 <= far < shifted <= 1.0
    assert far < 0.35  # the matcher rejects non-matches: no high floor on unrelated frames


def test_blank_frame_has_no_keypoints_and_zero_density(detector, frames):
    blank = detector.detect(np.full((128, 128, 3), 90, np.uint8))
    assert len(blank) == 0
    f0 = detector.detect(frames[0][0])
    assert match_density(detector, blank, f0) == 0.0
    assert match_density(detector, f0, blank) == 0.0


def test_orb_finds_keypoints_at_64_px():
    frame = sliding_frames(textured_strip(seed=3), 1, step_px=1, size_px=64)[0]
    assert len(make_detector("orb").detect(frame)) >= 30


def test_xfeat_reports_keypoints_in_input_pixels_at_64_px():
    frame = sliding_frames(textured_strip(seed=3), 1, step_px=1, size_px=64)[0]
    feats = make_detector("xfeat").detect(frame)
    assert len(feats) > 0
    assert feats.keypoints_xy.max() < 64 and feats.keypoints_xy.min() >= 0


def test_density_from_counts():
    assert density_from_counts(3, 12) == 0.25
    assert density_from_counts(5, 0) == 0.0


def test_ratio_test_rejects_ambiguous_matches():
    class M:
        def __init__(self, q, t, d):
            self.queryIdx, self.trainIdx, self.distance = q, t, d

    knn = [[M(0, 4, 1.0), M(0, 5, 2.0)], [M(1, 2, 1.0), M(1, 3, 1.1)], [M(2, 7, 3.0)]]
    np.testing.assert_array_equal(ratio_test_matches(knn, 0.75), [[0, 4], [2, 7]])


def test_a_detector_is_added_in_one_class():
    @register_detector("test-corner-count")
    class Toy(Detector):
        def detect(self, frame):
            return Features(np.zeros((1, 2), np.float32), np.zeros((1, 1), np.float32))

        def match(self, query, train):
            return np.zeros((1, 2), np.int64)

    try:
        det = make_detector("test-corner-count")
        f = det.detect(np.zeros((8, 8, 3), np.uint8))
        assert det.count_matches(f, f) == 1
    finally:
        DETECTORS.pop("test-corner-count")


@pytest.mark.parametrize("params", [{}, {"mnn_ratio": 0.9}, {"min_cossim": 0.5}])
def test_xfeat_count_matches_is_the_number_of_match_rows(frames, params):
    """The count-only path (the reward's hot loop) accepts exactly the rows match() returns."""
    det = make_detector("xfeat", **params)
    own, unrelated = frames
    feats = [det.detect(f) for f in (*own, unrelated)]
    counts = [(det.count_matches(q, t), len(det.match(q, t))) for q in feats for t in feats]
    assert all(fast == slow for fast, slow in counts)
    assert len({fast for fast, _ in counts}) > 2  # pairs of different overlap, not all-or-nothing
