import numpy as np
import pytest

from algorithms.voila.detectors import make_detector
from algorithms.voila.retrieval import DemoFeatures, ExpertRetriever, NoKeypointsError, window_candidates
from tests.algorithms.voila.synthetic import sliding_frames, textured_strip


def test_window_is_the_next_three_frames():
    np.testing.assert_array_equal(window_candidates(4, 20, 3), [5, 6, 7])


def test_window_is_clipped_at_the_end_of_the_demo():
    np.testing.assert_array_equal(window_candidates(17, 20, 3), [18, 19])
    np.testing.assert_array_equal(window_candidates(18, 20, 3), [19])
    np.testing.assert_array_equal(window_candidates(19, 20, 3), [19])


def test_window_starting_at_the_previous_frame_lets_the_index_wait():
    np.testing.assert_array_equal(window_candidates(4, 20, 3, start=0), [4, 5, 6])
    np.testing.assert_array_equal(window_candidates(18, 20, 3, start=0), [18, 19])
    np.testing.assert_array_equal(window_candidates(19, 20, 3, start=0), [19])


def test_window_rejects_an_index_outside_the_demo():
    with pytest.raises(IndexError, match="0..19"):
        window_candidates(20, 20, 3)


@pytest.fixture(scope="module")
def sift_demo():
    detector = make_detector("sift")
    frames = sliding_frames(textured_strip(seed=5), 12, step_px=20, size_px=96)
    return detector, frames, DemoFeatures.extract(frames, detector, source="strip")


def test_linear_search_finds_the_true_frame(sift_demo):
    detector, frames, demo = sift_demo
    retriever = ExpertRetriever(detector, demo)
    for truth in (0, 5, 11):
        index, counts = retriever.search_all(detector.detect(frames[truth]))
        assert index == truth
        assert counts.shape == (12,)


def test_window_search_never_moves_backwards(sift_demo):
    detector, frames, demo = sift_demo
    retriever = ExpertRetriever(detector, demo)
    # the observation is frame 2 but the previous closest was 6: the answer must stay ahead of 6
    index, counts = retriever.search_window(detector.detect(frames[2]), previous_index=6)
    assert index in (7, 8, 9)
    assert set(counts) == {7, 8, 9}


def test_window_search_picks_the_best_candidate(sift_demo):
    detector, frames, demo = sift_demo
    index, _ = ExpertRetriever(detector, demo).search_window(detector.detect(frames[8]), previous_index=5)
    assert index == 8


def test_window_start_0_keeps_a_stationary_imitator_on_its_frame(sift_demo):
    detector, frames, demo = sift_demo
    observation = detector.detect(frames[5])
    assert ExpertRetriever(detector, demo, window_start=0).search_window(observation, previous_index=5)[0] == 5
    assert ExpertRetriever(detector, demo).search_window(observation, previous_index=5)[0] == 6  # the paper's
    with pytest.raises(ValueError, match="window_start"):
        ExpertRetriever(detector, demo, window_start=2)


def test_demo_without_keypoints_names_the_file_and_the_fix():
    blank = np.full((5, 64, 64, 3), 77, np.uint8)
    with pytest.raises(NoKeypointsError, match=r"demo_blank\.mp4.*textured"):
        DemoFeatures.extract(blank, make_detector("sift"), source="demo_blank.mp4")


def test_empty_demo_is_an_error():
    with pytest.raises(NoKeypointsError, match="no frames"):
        DemoFeatures.extract(np.zeros((0, 64, 64, 3), np.uint8), make_detector("orb"), source="empty.mp4")
