"""Hausdorff distance and seed-level bootstrap statistics against hand-computed values."""

import numpy as np
import pandas as pd
import pytest

from benchmarks.analysis.metrics import (
    SeedScores,
    bootstrap_ci,
    compare,
    difference_interval,
    hausdorff_m,
    minimum_detectable_difference,
    paired_difference_interval,
    paired_seed_differences,
    paired_t_power,
    probability_of_improvement,
    score_interval,
    seed_scores,
    seeds_for_power,
    summarise,
    welch_t_interval,
)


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


# -- seed-level statistics ---------------------------------------------------------------------------
def _episodes(algorithm, per_seed_world, episodes=4, spread=0.0, rng=None):
    """Tidy rows: per_seed_world[world] = list of per-seed means; episodes spread symmetrically around them."""
    offsets = np.linspace(-spread, spread, episodes)
    rows = []
    for world, means in per_seed_world.items():
        for seed, m in enumerate(means):
            for e, off in enumerate(offsets):
                rows.append(dict(algorithm=algorithm, world=world, seed=seed, episode=e, hausdorff_m=m + off))
    return pd.DataFrame(rows)


def test_seed_scores_average_a_seeds_episodes_per_world():
    frame = _episodes("a", {"w1": [1.0, 3.0], "w2": [10.0, 20.0]}, episodes=4, spread=0.5)
    scores = seed_scores(frame)
    assert scores.worlds == ("w1", "w2") and scores.seeds == (0, 1) and scores.n_episodes == 16
    np.testing.assert_allclose(scores.values, [[1.0, 3.0], [10.0, 20.0]])


def test_episodes_do_not_narrow_a_seed_interval():
    # Two seeds whose episodes are tightly clustered: pooling episodes would give a narrow interval;
    # over seeds the 2-point bootstrap gives exactly [seed 0's mean, seed 1's mean] (see the hand count above).
    frame = _episodes("a", {"w": [0.0, 1.0]}, episodes=50, spread=0.01)
    mean, low, high = score_interval(seed_scores(frame), n_resamples=4000, seed=3)
    assert mean == pytest.approx(0.5)
    assert low == pytest.approx(0.0, abs=0.011) and high == pytest.approx(1.0, abs=0.011)


def test_joint_seed_resampling_keeps_a_seeds_worlds_together():
    # Seed 0 scores 0 on all 4 worlds, seed 1 scores 1: resampling whole seeds gives split means 0, .5, 1
    # with the 2-point law above, so the interval is [0, 1]. Resampling per world (rliable) draws each
    # world's 2 seeds independently: the split mean is Binomial(8, 1/2) / 8, P(<= 0) = 1/256 and
    # P(<= 1/8) = 9/256 > 2.5%, so its interval is [1/8, 7/8]: too narrow when one run drives every world.
    scores = SeedScores(("w1", "w2", "w3", "w4"), (0, 1), np.tile([0.0, 1.0], (4, 1)), 8)
    assert score_interval(scores, n_resamples=4000, seed=1)[1:] == pytest.approx((0.0, 1.0))
    assert score_interval(scores, n_resamples=4000, seed=1, resample="per-world")[1:] == pytest.approx((0.125, 0.875))
    with pytest.raises(ValueError, match="resample 'episodes' unknown"):
        score_interval(scores, resample="episodes")


def test_one_seed_has_no_interval_and_constant_scores_have_a_point_interval():
    single = SeedScores(("w",), (0,), np.array([[2.0]]), 3)
    mean, low, high = score_interval(single)
    assert mean == 2.0 and np.isnan(low) and np.isnan(high)
    constant = SeedScores(("w",), (0, 1, 2), np.full((1, 3), 2.0), 3)
    assert score_interval(constant) == (2.0, 2.0, 2.0)


def test_iqm_trims_the_outer_quartiles():
    # 8 scores on one world: trim_mean(0.25) drops the 2 lowest and 2 highest -> mean of 3, 4, 5, 6
    scores = SeedScores(("w",), tuple(range(8)), np.array([[-100.0, 1.0, 3.0, 4.0, 5.0, 6.0, 8.0, 900.0]]), 8)
    assert score_interval(scores, "iqm")[0] == pytest.approx(4.5)
    with pytest.raises(ValueError, match="statistic 'median' unknown"):
        score_interval(scores, "median")


def test_split_mean_weighs_worlds_equally():
    # world w1 has 3 seeds, w2 only 1 (a cell missing there): mean of world means, not of all scores
    scores = SeedScores(("w1", "w2"), (0, 1, 2), np.array([[1.0, 2.0, 3.0], [10.0, np.nan, np.nan]]), 4)
    assert score_interval(scores)[0] == pytest.approx((2.0 + 10.0) / 2)


def test_per_seed_is_each_seeds_mean_over_the_worlds_it_has():
    # seed 1 is missing on w2 (its mean is w1's alone); seed 2 has no world at all (NaN, not a warning)
    scores = SeedScores(("w1", "w2"), (0, 1, 2), np.array([[1.0, 2.0, np.nan], [3.0, np.nan, np.nan]]), 3)
    np.testing.assert_array_equal(scores.per_seed(), [2.0, 2.0, np.nan])


def test_difference_interval_brackets_the_true_difference_and_is_seeded():
    rng = np.random.default_rng(1)
    a = SeedScores(("w",), tuple(range(30)), rng.normal(2.0, 1.0, (1, 30)), 30)
    b = SeedScores(("w",), tuple(range(20)), rng.normal(5.0, 1.0, (1, 20)), 20)
    diff, low, high = difference_interval(a, b, seed=3)
    assert low < diff < high and low < -3.0 < high
    # about +-1.96 * sqrt(1/30 + 1/20) = +-0.57 around the difference
    assert 0.4 < (high - low) / 2 < 0.75
    assert difference_interval(a, b, seed=3) == (diff, low, high)


def test_difference_uses_shared_worlds_only():
    a = SeedScores(("w1", "w2"), (0, 1), np.array([[1.0, 1.0], [50.0, 50.0]]), 4)
    b = SeedScores(("w1",), (0, 1), np.array([[3.0, 3.0]]), 2)
    assert difference_interval(a, b) == (-2.0, -2.0, -2.0)
    c = SeedScores(("w3",), (0, 1), np.array([[3.0, 3.0]]), 2)
    assert all(np.isnan(v) for v in difference_interval(a, c))


def test_probability_of_improvement_by_hand():
    # lower is better. A's runs {1, 3}, B's {2, 4}: pairs (1<2, 1<4, 3>2, 3<4) -> 3 of 4 -> 0.75
    a = SeedScores(("w",), (0, 1), np.array([[1.0, 3.0]]), 2)
    b = SeedScores(("w",), (0, 1), np.array([[2.0, 4.0]]), 2)
    p, low, high = probability_of_improvement(a, b, seed=0)
    assert p == pytest.approx(0.75) and 0.0 <= low <= p <= high <= 1.0
    assert probability_of_improvement(b, a)[0] == pytest.approx(0.25)
    assert probability_of_improvement(a, a)[0] == pytest.approx(0.5)  # ties count half
    # averaged over worlds: on a second world A always wins -> (0.75 + 1) / 2
    a2 = SeedScores(("w", "v"), (0, 1), np.array([[1.0, 3.0], [0.0, 0.0]]), 4)
    b2 = SeedScores(("w", "v"), (0, 1), np.array([[2.0, 4.0], [9.0, 9.0]]), 4)
    assert probability_of_improvement(a2, b2)[0] == pytest.approx(0.875)


def test_summarise_reports_seeds_episodes_and_iqm():
    frame = pd.concat([_episodes("a", {"w": [1.0, 3.0]}, episodes=3, spread=0.5),
                       _episodes("b", {"w": [2.0, 2.0, 2.0]}, episodes=2)])
    out = summarise(frame, ["algorithm", "world"])
    assert list(out["algorithm"]) == ["a", "b"]
    assert list(out["n_seeds"]) == [2, 3] and list(out["n_episodes"]) == [6, 6]
    assert list(out["mean_m"]) == [2.0, 2.0] and list(out["iqm_m"]) == [2.0, 2.0]
    assert out.iloc[1][["ci_low_m", "ci_high_m"]].tolist() == [2.0, 2.0]
    with pytest.raises(ValueError, match="columns"):
        summarise(frame, ["nope"])


# -- paired differences ------------------------------------------------------------------------------
def _one_world(values, seeds=None) -> SeedScores:
    values = np.asarray(values, dtype=float)[None]
    return SeedScores(("w",), tuple(seeds or range(values.shape[1])), values, values.shape[1])


def test_constant_per_seed_differences_give_a_point_paired_interval_and_a_wide_unpaired_one():
    # seed s of B is seed s of A plus 10 m. Paired: every resample's difference is -10. Unpaired: A's mean
    # over 2 resampled seeds is 0, 1, 2 m with p 1/4, 1/2, 1/4 and B's 10, 11, 12 m, so A - B is -12 .. -8 m
    # with p 1/16 at either end (> 2.5%): the 95% percentile interval is [-12, -8] exactly.
    a, b = _one_world([0.0, 2.0]), _one_world([10.0, 12.0])
    assert paired_difference_interval(a, b) == pytest.approx((-10.0, -10.0, -10.0))
    assert difference_interval(a, b) == pytest.approx((-10.0, -12.0, -8.0))


def test_paired_interval_resamples_the_differences_by_hand():
    # differences -1 and +1 m: a resampled pair's mean is -1, 0, +1 (p 1/4, 1/2, 1/4) -> [-1, 1]; unpaired,
    # A's mean is 0, 2, 4 and B's 1, 2, 3 (same weights): A - B spans -3 .. +3, each end with p 1/16
    a, b = _one_world([0.0, 4.0]), _one_world([1.0, 3.0])
    assert paired_difference_interval(a, b) == pytest.approx((0.0, -1.0, 1.0))
    assert difference_interval(a, b) == pytest.approx((0.0, -3.0, 3.0))


def test_paired_interval_draws_one_seed_sample_for_every_world():
    # two worlds whose per-seed differences are -1 / -3 m on seed 0 and -3 / -1 m on seed 1: every
    # seed's difference averaged over the worlds is -2 m, so a joint draw of seeds gives -2 each time
    a = SeedScores(("u", "v"), (0, 1), np.array([[0.0, 0.0], [0.0, 0.0]]), 4)
    b = SeedScores(("u", "v"), (0, 1), np.array([[1.0, 3.0], [3.0, 1.0]]), 4)
    assert paired_difference_interval(a, b) == pytest.approx((-2.0, -2.0, -2.0))
    assert paired_seed_differences(a, b) == pytest.approx([-2.0, -2.0])
    low, high = paired_difference_interval(a, b, resample="per-world")[1:]  # seeds drawn per world: spread
    assert low < -2.0 < high


def test_paired_interval_uses_the_common_seeds_and_compare_falls_back_when_seeds_differ():
    a = _one_world([100.0, 0.0, 4.0], seeds=[0, 1, 2])  # seed 0 has no partner in B
    b = _one_world([1.0, 3.0], seeds=[1, 2])
    assert paired_difference_interval(a, b) == pytest.approx((0.0, -1.0, 1.0))  # seeds 1, 2 as above
    result = compare(a, b)
    assert not result.paired and result.diff == pytest.approx(104.0 / 3 - 2.0)
    assert (result.low, result.high) == (result.unpaired_low, result.unpaired_high)
    shared = compare(_one_world([0.0, 2.0]), _one_world([10.0, 12.0]))
    assert shared.paired and (shared.low, shared.high) == pytest.approx((-10.0, -10.0))
    # unpaired: the two-group bootstrap's [-12, -8] widened to Welch's t, -10 +- t(0.975, df 2) * sqrt(2)
    assert (shared.unpaired_low, shared.unpaired_high) == pytest.approx((-10.0 - 4.3027 * 2**0.5,
                                                                         -10.0 + 4.3027 * 2**0.5), abs=1e-3)
    assert shared.mdd == 0.0 and shared.seeds_needed == 2 and not shared.underpowered


def test_unpaired_interval_against_a_constant_reference_is_the_one_sample_t_of_the_learner():
    """A reference whose episodes do not depend on the seed has one value for every seed; a learner with a
    seed more than it is compared unpaired, and the interval must not be the percentile bootstrap's alone
    (narrower than the t interval at a handful of seeds), or one extra seed flips the verdict."""
    from scipy.stats import ttest_1samp

    learner = [40.0, 60.0, 75.0, 50.0, 48.0, 70.0]
    a, b = _one_world(learner, seeds=list(range(6))), _one_world([80.0] * 5, seeds=list(range(5)))
    result = compare(a, b)
    t = ttest_1samp(np.asarray(learner) - 80.0, 0.0).confidence_interval(0.95)
    assert not result.paired and result.diff == pytest.approx(np.mean(learner) - 80.0)
    assert result.low <= t.low + 1e-9 and result.high >= t.high - 1e-9
    assert welch_t_interval(a, b) == pytest.approx((t.low, t.high))
    boot = difference_interval(a, b)
    assert boot[2] - boot[1] < t.high - t.low  # the bootstrap alone is the narrower one here


def test_compare_calls_a_small_noisy_difference_underpowered():
    # per-seed differences -3, -1, +1, +3, -0.5 m: mean -0.1, sd 2.3 m; five seeds detect about 3.9 m
    a, b = _one_world([7.0, 9.0, 11.0, 13.0, 9.5]), _one_world([10.0] * 5)
    result = compare(a, b)
    sd = float(np.std([-3.0, -1.0, 1.0, 3.0, -0.5], ddof=1))
    assert result.mdd == pytest.approx(minimum_detectable_difference(sd, 5)) and result.mdd > 3.0
    assert result.low < 0 < result.high and result.underpowered
    assert result.seeds_needed == seeds_for_power(-0.1, sd) > 1000


# -- power of the paired t-test ----------------------------------------------------------------------
def test_power_at_no_difference_is_the_test_level():
    assert paired_t_power(0.0, 1.0, 5) == pytest.approx(0.05)
    assert paired_t_power(0.0, 3.0, 20, alpha=0.01) == pytest.approx(0.01)


def test_minimum_detectable_difference_approaches_the_normal_formula_for_many_seeds():
    # for large n the t-test is the z-test: MDD = (z_0.975 + z_0.8) sd / sqrt(n) = 2.8016 sd / sqrt(n)
    from scipy.stats import norm

    closed_form = (norm.ppf(0.975) + norm.ppf(0.8)) * 2.0 / np.sqrt(10_000)
    assert minimum_detectable_difference(2.0, 10_000) == pytest.approx(closed_form, rel=2e-4)
    assert minimum_detectable_difference(1.0, 5) == pytest.approx(1.682, abs=1e-3)  # G*Power's d for n = 5


def test_minimum_detectable_difference_has_80_percent_power_in_simulation():
    # 200,000 simulated 5-seed experiments at the MDD: the paired t-test rejects in 80% of them
    from scipy.stats import t

    n, sd = 5, 2.0
    mdd = minimum_detectable_difference(sd, n)
    x = np.random.default_rng(0).normal(mdd, sd, (200_000, n))
    statistic = x.mean(axis=1) / (x.std(axis=1, ddof=1) / np.sqrt(n))
    assert np.mean(np.abs(statistic) > t.ppf(0.975, n - 1)) == pytest.approx(0.80, abs=0.005)


def test_seeds_for_power_is_the_first_seed_count_that_reaches_it():
    n = seeds_for_power(1.0, 2.0)
    assert paired_t_power(1.0, 2.0, n - 1) < 0.8 <= paired_t_power(1.0, 2.0, n)
    assert n == seeds_for_power(-1.0, 2.0)  # two-sided: the sign does not matter
    assert seeds_for_power(minimum_detectable_difference(2.0, 7) * 1.0001, 2.0) == 7
    assert np.isnan(seeds_for_power(0.0, 2.0)) and np.isnan(minimum_detectable_difference(2.0, 1))


def test_the_paired_verdict_interval_is_never_narrower_than_the_paired_t_interval():
    from scipy.stats import t as student_t

    from benchmarks.analysis.metrics import SeedScores, compare, paired_t_interval

    # five seeds, per-seed differences -4, -2, -3, -1, -5 m (mean -3, sd 1.58): t interval by hand
    b = np.array([[50.0, 40.0, 45.0, 42.0, 48.0]])
    a = b + np.array([[-4.0, -2.0, -3.0, -1.0, -5.0]])
    half = student_t.ppf(0.975, 4) * np.std([-4, -2, -3, -1, -5], ddof=1) / np.sqrt(5)
    assert paired_t_interval(np.array([-4.0, -2.0, -3.0, -1.0, -5.0])) == pytest.approx((-3 - half, -3 + half))
    d = compare(SeedScores(("w",), tuple(range(5)), a, 5), SeedScores(("w",), tuple(range(5)), b, 5))
    assert (d.paired_t_low, d.paired_t_high) == pytest.approx((-3 - half, -3 + half))
    assert d.paired_boot_low >= d.paired_t_low and d.paired_boot_high <= d.paired_t_high  # the bootstrap is narrower
    assert (d.low, d.high) == pytest.approx((d.paired_t_low, d.paired_t_high))  # the envelope decides
    assert paired_t_interval(np.array([2.0, 2.0])) == (2.0, 2.0) and np.isnan(paired_t_interval(np.array([1.0]))[0])
