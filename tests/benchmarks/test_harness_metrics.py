"""Hausdorff distance and bootstrap intervals against hand-computed values."""

import numpy as np
import pandas as pd
import pytest

from benchmarks.metrics import bootstrap_ci, hausdorff_m, summarise


def test_hausdorff_identical_paths_is_zero():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert hausdorff_m(xy, xy) == 0.0


def test_hausdorff_parallel_offset_lines():
    a = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    b = a + [0.0, 0.5]
    assert hausdorff_m(a, b) == pytest.approx(0.5)


def test_hausdorff_is_symmetric_max_of_directions():
    # A stops halfway: every point of A is on B (A->B = 0), but B's end (4, 0) is 2 m from A's end (2, 0).
    a = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    b = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])
    assert hausdorff_m(a, b) == pytest.approx(2.0)
    assert hausdorff_m(b, a) == pytest.approx(2.0)


def test_hausdorff_outlier_point_dominates():
    # a 3-4-5 triangle: the wanderer's point (3, 4) is 5 m from the expert's only point (0, 0)
    assert hausdorff_m(np.array([[0.0, 0.0], [3.0, 4.0]]), np.array([[0.0, 0.0]])) == pytest.approx(5.0)


@pytest.mark.parametrize("bad", [np.zeros((0, 2)), np.zeros((3, 3)), np.array([[0.0, np.nan]])])
def test_hausdorff_rejects_bad_arrays(bad):
    with pytest.raises(ValueError, match="trajectory_xy"):
        hausdorff_m(bad, np.zeros((2, 2)))


def test_ci_of_constant_and_single_samples_is_the_value():
    assert bootstrap_ci([2.5, 2.5, 2.5]) == (2.5, 2.5, 2.5)
    assert bootstrap_ci([1.25]) == (1.25, 1.25, 1.25)
    mean, low, high = bootstrap_ci([])
    assert np.isnan(mean) and np.isnan(low) and np.isnan(high)


def test_ci_two_point_sample_by_hand():
    # Resampling [0, 1] with replacement: mean 0 w.p. 1/4, 0.5 w.p. 1/2, 1 w.p. 1/4, so the 2.5% and
    # 97.5% percentiles of the bootstrap distribution are 0 and 1.
    mean, low, high = bootstrap_ci([0.0, 1.0], seed=3, n_resamples=4000)
    assert mean == 0.5
    assert low == pytest.approx(0.0)
    assert high == pytest.approx(1.0)


def test_ci_is_seeded_and_brackets_the_mean():
    x = np.random.default_rng(0).normal(3.0, 1.0, size=40)
    first, again = bootstrap_ci(x, seed=7), bootstrap_ci(x, seed=7)
    assert first == again
    mean, low, high = first
    assert low < mean < high
    # for n=40 the interval is about +-1.96 sd/sqrt(n) = +-0.31 m around the mean
    assert 0.2 < (high - low) / 2 < 0.45


def test_summarise_groups_and_counts():
    frame = pd.DataFrame({"algorithm": ["a", "a", "b", "b", "b"], "world": ["w"] * 5,
                          "hausdorff_m": [1.0, 3.0, 2.0, 2.0, 2.0]})
    out = summarise(frame, ["algorithm", "world"])
    assert list(out["algorithm"]) == ["a", "b"]
    assert list(out["n"]) == [2, 3]
    assert list(out["mean_m"]) == [2.0, 2.0]
    assert out.iloc[1][["ci_low_m", "ci_high_m"]].tolist() == [2.0, 2.0]
    with pytest.raises(ValueError, match="columns"):
        summarise(frame, ["nope"])
