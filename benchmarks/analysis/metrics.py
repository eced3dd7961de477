"""Trajectory metrics and seed-level confidence intervals: pure functions on arrays and tidy frames.

Karnan et al., ICRA 2022 (VOILA), Sec. V: imitation is scored by the Hausdorff distance between the
imitator's and the expert's trajectories (lower is better), averaged over five trials per track.

Statistics follow rliable (Agarwal et al., "Deep RL at the Edge of the Statistical Precipice", NeurIPS
2021): the independent unit is a training run (a seed), not an episode, because every episode of a seed
is driven by one policy. So each seed first gets one score per world (the mean over that seed's episodes
there), and intervals come from bootstrapping seeds (``scipy.stats.bootstrap``, percentile, seeded).

- :func:`hausdorff_m`: symmetric Hausdorff distance = max of both directed distances (scipy), metres.
- :func:`seed_scores`: a group's episodes -> :class:`SeedScores` (world x seed matrix of means).
- :func:`score_interval`: mean or interquartile mean (IQM) over worlds and seeds, with a bootstrap interval.
- :func:`difference_interval`: statistic(A) - statistic(B), seeds of A and B resampled independently.
- :func:`paired_difference_interval`: the same on the seeds both groups have, one seed sample for both
  (entries of a suite share seeds, evaluation spawns and, per seed, the encoder: seed s of A and of B
  meet the same nuisances, so their difference is the unit of evidence).
- :func:`compare`: both intervals, the one a verdict uses, and the paired t-test's power figures
  (:func:`minimum_detectable_difference`, :func:`seeds_for_power`).
- :func:`probability_of_improvement`: P(a run of A scores lower than a run of B), averaged over worlds.
- :func:`summarise`: one row per group (n seeds, n episodes, mean and IQM with intervals).
- :func:`bootstrap_ci`: mean and interval of a plain sample (e.g. per-seed scores).

Split aggregates are stratified over worlds: every world of the split is in every bootstrap sample with
equal weight. Resampling (``resample``):

- ``"seeds"`` (default): a bootstrap sample draws seeds with replacement and takes each drawn seed's
  scores on *all* worlds, because one seed's policy drives every world (its scores are correlated).
- ``"per-world"``: rliable's ``StratifiedBootstrap``: seeds are redrawn independently within each world,
  as if each world had its own runs (right when they do; too narrow when one run covers every world).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import brentq
from scipy.stats import bootstrap, nct, t, trim_mean

from core.trajectory import hausdorff_m  # noqa: F401  (re-exported: the harness scores through it)

CI_METHOD = "percentile"
"""Bootstrap interval method. Percentile rather than scipy's default BCa: BCa is undefined (NaN plus a
warning) on the small, often tied samples a smoke or quick run produces, and percentile intervals are
easy to check by hand (rliable uses percentile intervals too)."""

N_RESAMPLES = 2000
RESAMPLE_MODES = ("seeds", "per-world")
STATISTICS = ("mean", "iqm")


def bootstrap_ci(values: Sequence[float] | np.ndarray, seed: int = 0, confidence: float = 0.95,
                 n_resamples: int = N_RESAMPLES) -> tuple[float, float, float]:
    """(mean, low, high) of a plain sample ``values`` [N] with a seeded bootstrap interval of the mean.

    A single value or a constant sample has no spread to resample: its interval is the value itself.
    """
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(x.mean())
    if x.size == 1 or np.all(x == x[0]):
        return mean, mean, mean
    res = bootstrap((x,), np.mean, confidence_level=confidence, n_resamples=n_resamples,
                    method=CI_METHOD, rng=np.random.default_rng(seed))
    return mean, float(res.confidence_interval.low), float(res.confidence_interval.high)


# -- per-seed scores ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class SeedScores:
    """One group's per-seed scores: ``values`` float [W, S] = mean over a seed's episodes on a world
    (NaN where that seed has no episode on that world); worlds [W] and seeds [S] label the axes."""

    worlds: tuple[str, ...]
    seeds: tuple[int, ...]
    values: np.ndarray
    n_episodes: int

    @property
    def n_seeds(self) -> int:
        return len(self.seeds)

    def restricted(self, worlds: Sequence[str]) -> SeedScores:
        """The same scores on ``worlds`` only (those this group has)."""
        keep = [i for i, w in enumerate(self.worlds) if w in set(worlds)]
        return SeedScores(tuple(self.worlds[i] for i in keep), self.seeds, self.values[keep], self.n_episodes)

    def with_seeds(self, seeds: Sequence[int]) -> SeedScores:
        """The same scores on ``seeds`` only, in that order (each must be one of this group's)."""
        index = [self.seeds.index(s) for s in seeds]
        return SeedScores(self.worlds, tuple(seeds), self.values[:, index], self.n_episodes)


    def per_seed(self) -> np.ndarray:
        """float [S]: each seed's mean over the worlds it has (NaN for a seed with none), the sample the
        t intervals are taken over."""
        with warnings.catch_warnings():  # a seed with no world: NaN, dropped by the caller
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmean(self.values, axis=0)

    def pooled(self, name: str = "pooled") -> SeedScores:
        """[1, S]: each seed's mean over this group's worlds, as one pseudo-world (to compare groups that
        share no world, e.g. a policy at home against the same policy on a new floor)."""
        return SeedScores((name,), self.seeds, _mean_over_worlds(np.moveaxis(self.values, 1, 0)[:, :, None])[None],
                          self.n_episodes)


def seed_scores(frame: pd.DataFrame, value: str = "hausdorff_m") -> SeedScores:
    """Rows of one group (``world``, ``seed``, ``value`` columns; one row per episode) -> :class:`SeedScores`."""
    missing = [c for c in ("world", "seed", value) if c not in frame.columns]
    if missing:
        raise ValueError(f"seed_scores: columns {missing} are not in the frame (has {list(frame.columns)})")
    rows = frame[np.isfinite(frame[value].to_numpy(np.float64))]
    table = rows.groupby(["world", "seed"], sort=True)[value].mean().unstack("seed")
    return SeedScores(tuple(str(w) for w in table.index), tuple(int(s) for s in table.columns),
                      table.to_numpy(np.float64), int(len(rows)))


# -- statistics on [..., W, S] score arrays (leading axes: bootstrap batch) --------------------------
def _mean_over_worlds(values: np.ndarray) -> np.ndarray:
    """[..., W, S] -> [...]: mean over seeds per world, then over worlds (each world weighs the same)."""
    with warnings.catch_warnings():  # a world no drawn seed has: NaN, skipped by the outer nanmean
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(np.nanmean(values, axis=-1), axis=-1)


def _iqm(values: np.ndarray) -> np.ndarray:
    """[..., W, S] -> [...]: interquartile mean of all (world, seed) scores (rliable's ``aggregate_iqm``)."""
    flat = values.reshape(*values.shape[:-2], -1)
    if not np.isnan(flat).any():
        return np.asarray(trim_mean(flat, 0.25, axis=-1))
    # a seed without episodes on some world (rare: cells evaluated on different worlds): row by row
    rows = flat.reshape(-1, flat.shape[-1])
    out = np.array([trim_mean(r[~np.isnan(r)], 0.25) if (~np.isnan(r)).any() else np.nan for r in rows])
    return out.reshape(flat.shape[:-1])


_STATISTIC: dict[str, Callable[[np.ndarray], np.ndarray]] = {"mean": _mean_over_worlds, "iqm": _iqm}


def _statistic(name: str) -> Callable[[np.ndarray], np.ndarray]:
    if name not in _STATISTIC:
        raise ValueError(f"statistic {name!r} unknown; use one of {STATISTICS}")
    return _STATISTIC[name]


def _check_resample(resample: str) -> None:
    if resample not in RESAMPLE_MODES:
        raise ValueError(f"resample {resample!r} unknown; use one of {RESAMPLE_MODES}")


def _draw(scores: SeedScores, index: np.ndarray, resample: str) -> np.ndarray:
    """Scores [..., W, S] of resampled seed positions ``index`` [..., S] (``seeds``) or [..., W, S]
    (``per-world``: one independent draw per world)."""
    if resample == "seeds":
        return np.moveaxis(scores.values[:, index], 0, -2)  # [W, ..., S] -> [..., W, S]
    values = scores.values.reshape((1,) * (index.ndim - 2) + scores.values.shape)
    return np.take_along_axis(values, index, axis=-1)


def _index_sample(scores: SeedScores, resample: str) -> list[np.ndarray]:
    """What scipy resamples: seed positions, one sample (``seeds``) or one per world (``per-world``)."""
    positions = np.arange(scores.n_seeds)
    return [positions] if resample == "seeds" else [positions] * len(scores.worlds)


def _from_index_samples(scores: SeedScores, samples: Sequence[np.ndarray], resample: str) -> np.ndarray:
    if resample == "seeds":
        return _draw(scores, samples[0], resample)
    return _draw(scores, np.stack(np.broadcast_arrays(*samples), axis=-2), resample)


def _nan3() -> tuple[float, float, float]:
    return float("nan"), float("nan"), float("nan")


def score_interval(scores: SeedScores, statistic: str = "mean", seed: int = 0, confidence: float = 0.95,
                   n_resamples: int = N_RESAMPLES, resample: str = "seeds") -> tuple[float, float, float]:
    """(point, low, high) of ``statistic`` ("mean" | "iqm") over a group's worlds and seeds.

    The interval bootstraps seeds (see the module docstring for ``resample``). One seed has no spread
    to resample: the interval is NaN (unknown), not the point. Constant scores give the point itself.
    """
    stat, _ = _statistic(statistic), _check_resample(resample)
    if scores.values.size == 0 or not np.isfinite(scores.values).any():
        return _nan3()
    point = float(stat(scores.values))
    if scores.n_seeds < 2:
        return point, float("nan"), float("nan")
    finite = scores.values[np.isfinite(scores.values)]
    if np.all(finite == finite[0]):
        return point, point, point

    def boot(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        return stat(_from_index_samples(scores, samples, resample))

    res = bootstrap(_index_sample(scores, resample), boot, confidence_level=confidence, n_resamples=n_resamples,
                    method=CI_METHOD, vectorized=True, paired=False, rng=np.random.default_rng(seed))
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)


def _two_group_bootstrap(a: SeedScores, b: SeedScores, fn: Callable[[np.ndarray, np.ndarray], np.ndarray],
                         seed: int, confidence: float, n_resamples: int, resample: str) -> tuple[float, float]:
    """Percentile interval of ``fn(scores A [..., W, S], scores B [..., W, S])``, A's and B's seeds
    resampled independently (they are different runs)."""
    ia, ib = _index_sample(a, resample), _index_sample(b, resample)

    def boot(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        return fn(_from_index_samples(a, samples[:len(ia)], resample),
                  _from_index_samples(b, samples[len(ia):], resample))

    res = bootstrap([*ia, *ib], boot, confidence_level=confidence, n_resamples=n_resamples, method=CI_METHOD,
                    vectorized=True, paired=False, rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _common_worlds(a: SeedScores, b: SeedScores) -> tuple[SeedScores, SeedScores]:
    worlds = [w for w in a.worlds if w in set(b.worlds)]
    return a.restricted(worlds), b.restricted(worlds)


def difference_interval(a: SeedScores, b: SeedScores, statistic: str = "mean", seed: int = 0,
                        confidence: float = 0.95, n_resamples: int = N_RESAMPLES,
                        resample: str = "seeds") -> tuple[float, float, float]:
    """(stat(A) - stat(B), low, high) on the worlds both groups have; A's and B's seeds resampled
    independently. NaN interval when either group has fewer than two seeds; NaN all when no world is shared."""
    stat, _ = _statistic(statistic), _check_resample(resample)
    a, b = _common_worlds(a, b)
    if not a.worlds:
        return _nan3()
    diff = float(stat(a.values) - stat(b.values))
    if a.n_seeds < 2 or b.n_seeds < 2:
        return diff, float("nan"), float("nan")
    fa, fb = a.values[np.isfinite(a.values)], b.values[np.isfinite(b.values)]
    if np.all(fa == fa[0]) and np.all(fb == fb[0]):
        return diff, diff, diff
    low, high = _two_group_bootstrap(a, b, lambda x, y: stat(x) - stat(y), seed, confidence, n_resamples,
                                     resample)
    return diff, low, high


def _common_seeds(a: SeedScores, b: SeedScores) -> tuple[SeedScores, SeedScores]:
    """A and B on the seeds both have, in A's order (the pairs of a paired comparison)."""
    seeds = [s for s in a.seeds if s in set(b.seeds)]
    return a.with_seeds(seeds), b.with_seeds(seeds)


def paired_difference_interval(a: SeedScores, b: SeedScores, statistic: str = "mean", seed: int = 0,
                               confidence: float = 0.95, n_resamples: int = N_RESAMPLES,
                               resample: str = "seeds") -> tuple[float, float, float]:
    """(stat(A) - stat(B), low, high) on the worlds and seeds both groups have, a bootstrap sample drawing
    one set of seed positions for both (``resample="per-world"``: one set per world, shared by A and B), so
    what seed s shares between A and B (spawns, encoder) cancels. Constant per-seed differences give the
    point itself; fewer than two common seeds a NaN interval; no common world or seed NaN all."""
    stat, _ = _statistic(statistic), _check_resample(resample)
    a, b = _common_seeds(*_common_worlds(a, b))
    if not a.worlds or not a.seeds:
        return _nan3()
    diff = float(stat(a.values) - stat(b.values))
    if a.n_seeds < 2:
        return diff, float("nan"), float("nan")
    gaps = (a.values - b.values)[np.isfinite(a.values - b.values)]
    if statistic == "mean" and gaps.size and np.all(gaps == gaps[0]) and np.array_equal(
            np.isfinite(a.values), np.isfinite(b.values)):
        return diff, diff, diff

    def boot(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        return stat(_from_index_samples(a, samples, resample)) - stat(_from_index_samples(b, samples, resample))

    res = bootstrap(_index_sample(a, resample), boot, confidence_level=confidence, n_resamples=n_resamples,
                    method=CI_METHOD, vectorized=True, paired=False, rng=np.random.default_rng(seed))
    return diff, float(res.confidence_interval.low), float(res.confidence_interval.high)


def paired_seed_differences(a: SeedScores, b: SeedScores) -> np.ndarray:
    """Per common seed, A's mean over the common worlds minus B's: float [S] (the paired t-test's sample;
    their mean is :func:`paired_difference_interval`'s point when no score is missing)."""
    a, b = _common_seeds(*_common_worlds(a, b))
    if not a.worlds:
        return np.zeros(0)
    return a.per_seed() - b.per_seed()


# -- power of a paired comparison (two-sided paired t-test) -------------------------------------------
POWER = 0.8
ALPHA = 0.05


def paired_t_power(difference: float, sd: float, n: int, alpha: float = ALPHA) -> float:
    """Power of the two-sided paired t-test at level ``alpha`` to detect a true mean difference
    ``difference`` from ``n`` pairs whose differences have standard deviation ``sd``: P(|T| > t_crit) with
    T noncentral t (df n - 1, noncentrality difference sqrt(n) / sd)."""
    df = n - 1
    critical = t.ppf(1 - alpha / 2, df)
    shift = abs(float(difference)) * np.sqrt(n) / float(sd)
    # P(T < -c | shift) = P(T > c | -shift): scipy's nct.cdf is NaN far in the lower tail (shift >= 10),
    # its sf of the mirrored test is finite everywhere this module asks (n 2..1e5, shift 0..60)
    return float(nct.sf(critical, df, shift) + nct.sf(critical, df, -shift))


def minimum_detectable_difference(sd: float, n: int, power: float = POWER, alpha: float = ALPHA) -> float:
    """Smallest true mean difference [units of ``sd``'s sample] the two-sided paired t-test detects with
    probability ``power`` from ``n`` pairs of difference standard deviation ``sd``. NaN below two pairs or
    for a NaN sd; 0 when the differences do not vary (any difference is then seen)."""
    if n < 2 or not np.isfinite(sd):
        return float("nan")
    if sd == 0:
        return 0.0
    high = 1.0
    while paired_t_power(high, 1.0, n, alpha) < power:  # bracket the effect size (in sd units)
        high *= 2.0
    return float(sd) * brentq(lambda d: paired_t_power(d, 1.0, n, alpha) - power, 0.0, high, xtol=1e-10)


def seeds_for_power(difference: float, sd: float, power: float = POWER, alpha: float = ALPHA,
                    max_seeds: int = 100_000) -> float:
    """Fewest pairs (seeds) with which the two-sided paired t-test detects a true mean difference
    ``difference`` with probability ``power``, at difference standard deviation ``sd``: an integer >= 2, or
    NaN for a zero or NaN difference or beyond ``max_seeds``."""
    if not np.isfinite(difference) or not np.isfinite(sd) or difference == 0:
        return float("nan")
    if sd == 0:
        return 2.0

    def enough(n: int) -> bool:
        return paired_t_power(difference, sd, n, alpha) >= power

    low, high = 1, 2  # power grows with n: double to bracket, then bisect
    while not enough(high):
        low, high = high, high * 2
        if high > max_seeds:
            return float("nan")
    while high - low > 1:
        middle = (low + high) // 2
        low, high = (low, middle) if enough(middle) else (middle, high)
    return float(high)


@dataclass(frozen=True)
class Difference:
    """stat(A) - stat(B) with both intervals and the power figures of the paired comparison.

    ``low``/``high`` are the interval a verdict uses: the paired one when A and B have the same seeds
    (``paired``), else the unpaired one. ``mdd`` is the minimum detectable difference at 80% power (two-sided
    alpha 0.05) from the standard deviation of the per-seed differences on the common seeds, and
    ``seeds_needed`` the seeds the observed difference would need for that power (NaN: not computable)."""

    diff: float
    low: float
    high: float
    paired: bool
    paired_low: float
    paired_high: float
    unpaired_low: float
    unpaired_high: float
    n_seeds: int
    mdd: float
    seeds_needed: float
    paired_boot_low: float = float("nan")
    paired_boot_high: float = float("nan")
    """The paired percentile bootstrap alone (``paired_low``/``high`` is its envelope with the paired t)."""
    paired_t_low: float = float("nan")
    paired_t_high: float = float("nan")
    """The paired t interval alone (per-seed differences of the mean; NaN for other statistics)."""
    median_gap: float = float("nan")
    """The median of the per-seed differences (NaN unpaired)."""
    leave_one_out_low: float = float("nan")
    leave_one_out_high: float = float("nan")
    """The smallest and largest mean of the per-seed differences with one seed left out (NaN below 3 seeds)."""

    @property
    def robust(self) -> bool:
        """The interval excludes 0, and the median of the per-seed differences and every leave-one-out mean
        have the same sign: no single seed, and no skew of a few, carries the verdict."""
        if self.high < 0:
            return bool(self.median_gap < 0 and self.leave_one_out_high < 0)
        if self.low > 0:
            return bool(self.median_gap > 0 and self.leave_one_out_low > 0)
        return False

    @property
    def underpowered(self) -> bool:
        """The interval includes 0 and the observed difference is smaller than the detectable one: the
        comparison could not have told the groups apart, which is not evidence that they are alike."""
        includes_zero = not (self.high < 0 or self.low > 0)
        return bool(includes_zero and np.isfinite(self.mdd) and abs(self.diff) < self.mdd)


def compare(a: SeedScores, b: SeedScores, statistic: str = "mean", seed: int = 0, confidence: float = 0.95,
            n_resamples: int = N_RESAMPLES, resample: str = "seeds") -> Difference:
    """:class:`Difference` of A and B: the paired interval decides when both have the same seeds (two or
    more), the unpaired one otherwise; both are kept. Each is the envelope of its percentile bootstrap and
    its t interval (paired t; Welch's t for the unpaired one), for the mean. ``n_seeds``: the common seeds (paired) or the smaller
    group's (unpaired)."""
    kwargs = dict(statistic=statistic, seed=seed, confidence=confidence, n_resamples=n_resamples, resample=resample)
    diff, boot_unpaired_low, boot_unpaired_high = difference_interval(a, b, **kwargs)
    # the same envelope as the paired side's below, with Welch's t: a learner with six seeds against a
    # reference that has five identical ones is otherwise read by the narrower percentile bootstrap alone,
    # and its verdict would flip with one seed more or less
    welch_low, welch_high = (welch_t_interval(a, b, confidence) if statistic == "mean"
                             else (float("nan"), float("nan")))
    unpaired_low, unpaired_high = float(np.fmin(boot_unpaired_low, welch_low)), float(np.fmax(boot_unpaired_high, welch_high))
    _, boot_low, boot_high = paired_difference_interval(a, b, **kwargs)
    gaps = paired_seed_differences(a, b)
    gaps = gaps[np.isfinite(gaps)]
    sd = float(np.std(gaps, ddof=1)) if gaps.size >= 2 else float("nan")
    t_low, t_high = paired_t_interval(gaps, confidence) if statistic == "mean" else (float("nan"), float("nan"))
    # With 5 seeds the percentile bootstrap of a mean covers less than it says (its interval is about a third
    # narrower than the t interval of the same differences), so a paired verdict needs both to agree: the
    # interval used is the envelope of the two (never narrower than the t interval the power figures assume).
    paired_low, paired_high = np.fmin(boot_low, t_low), np.fmax(boot_high, t_high)
    paired = set(a.seeds) == set(b.seeds) and a.n_seeds >= 2
    low, high = (paired_low, paired_high) if paired else (unpaired_low, unpaired_high)
    loo = leave_one_out_means(gaps) if paired else np.zeros(0)
    return Difference(diff, float(low), float(high), paired, float(paired_low), float(paired_high), unpaired_low,
                      unpaired_high, len(gaps) if paired else min(a.n_seeds, b.n_seeds),
                      minimum_detectable_difference(sd, gaps.size), seeds_for_power(diff, sd),
                      boot_low, boot_high, t_low, t_high,
                      float(np.median(gaps)) if paired and gaps.size else float("nan"),
                      float(loo.min()) if loo.size else float("nan"), float(loo.max()) if loo.size else float("nan"))


def leave_one_out_means(gaps: np.ndarray) -> np.ndarray:
    """The mean of ``gaps`` [S] with each one left out in turn: float [S] (empty below 3 values, where one
    left out leaves a single seed)."""
    gaps = np.asarray(gaps, dtype=np.float64)
    if gaps.size < 3:
        return np.zeros(0)
    return (gaps.sum() - gaps) / (gaps.size - 1)


def paired_t_interval(gaps: np.ndarray, confidence: float = 0.95) -> tuple[float, float]:
    """The t interval of the mean of per-seed differences ``gaps`` [S] (scipy's one-sample t test); NaN
    below two; the point itself when they do not vary."""
    from scipy.stats import ttest_1samp

    gaps = np.asarray(gaps, dtype=np.float64)
    if gaps.size < 2:
        return float("nan"), float("nan")
    if np.all(gaps == gaps[0]):
        return float(gaps[0]), float(gaps[0])
    ci = ttest_1samp(gaps, 0.0).confidence_interval(confidence)
    return float(ci.low), float(ci.high)


def welch_t_interval(a: SeedScores, b: SeedScores, confidence: float = 0.95) -> tuple[float, float]:
    """Welch's t interval of mean(A) - mean(B) over seeds, each seed scored by its mean over the worlds both
    groups have (scipy's unequal-variance two-sample t test); NaN when either has fewer than two seeds or
    no world is shared; the point itself when neither varies. Against a group that does not vary (a
    reference whose episodes do not depend on the seed) it is the one-sample t interval of A's seeds."""
    from scipy.stats import ttest_ind

    a, b = _common_worlds(a, b)
    if not a.worlds or a.n_seeds < 2 or b.n_seeds < 2:
        return float("nan"), float("nan")
    xa, xb = a.per_seed(), b.per_seed()
    xa, xb = xa[np.isfinite(xa)], xb[np.isfinite(xb)]
    if xa.size < 2 or xb.size < 2:
        return float("nan"), float("nan")
    if np.all(xa == xa[0]) and np.all(xb == xb[0]):
        point = float(xa[0] - xb[0])
        return point, point
    with warnings.catch_warnings():  # scipy warns on nearly constant samples; the interval is still right
        warnings.simplefilter("ignore", RuntimeWarning)
        ci = ttest_ind(xa, xb, equal_var=False).confidence_interval(confidence)
    return float(ci.low), float(ci.high)


def _p_lower(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """[..., W, S] x [..., W, T] -> [...]: P(x < y) + P(x = y) / 2 over seed pairs, averaged over worlds
    (rliable's probability of improvement: the Mann-Whitney U statistic over m*n, per task)."""
    xs, ys = x[..., :, None], y[..., None, :]
    wins = (xs < ys) + 0.5 * (xs == ys)
    valid = np.isfinite(xs) & np.isfinite(ys)
    with warnings.catch_warnings(), np.errstate(invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        per_world = np.where(valid, wins, 0.0).sum(axis=(-2, -1)) / valid.sum(axis=(-2, -1))
        return np.nanmean(per_world, axis=-1)


def probability_of_improvement(a: SeedScores, b: SeedScores, seed: int = 0, confidence: float = 0.95,
                               n_resamples: int = N_RESAMPLES, resample: str = "seeds") -> tuple[float, float, float]:
    """(P(A better than B), low, high): lower is better, so the chance that a run of A scores *lower*
    than a run of B on a world (ties count half), averaged over the shared worlds."""
    _check_resample(resample)
    a, b = _common_worlds(a, b)
    if not a.worlds:
        return _nan3()
    point = float(_p_lower(a.values, b.values))
    if a.n_seeds < 2 or b.n_seeds < 2:
        return point, float("nan"), float("nan")
    low, high = _two_group_bootstrap(a, b, _p_lower, seed, confidence, n_resamples, resample)
    return point, low, high


SUMMARY_COLUMNS = ("n_seeds", "n_episodes", "mean_m", "ci_low_m", "ci_high_m", "iqm_m", "iqm_ci_low_m",
                   "iqm_ci_high_m")


def summarise(frame: pd.DataFrame, by: Sequence[str], value: str = "hausdorff_m", seed: int = 0,
              confidence: float = 0.95, resample: str = "seeds") -> pd.DataFrame:
    """Per group of ``by`` columns: seed-level mean and IQM of ``value`` with bootstrap intervals.

    frame: tidy, one row per (cell x world x episode) with ``world`` and ``seed`` columns. A group that
    spans several worlds (``by`` without ``world``) is aggregated stratified over them. Returns columns
    ``[*by, *SUMMARY_COLUMNS]``, groups in sorted order.
    """
    missing = [c for c in (*by, value, "world", "seed") if c not in frame.columns]
    if missing:
        raise ValueError(f"summarise: columns {missing} are not in the frame (has {list(frame.columns)})")
    rows = []
    for key, group in frame.groupby(list(by), sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        scores = seed_scores(group, value)
        mean, low, high = score_interval(scores, "mean", seed=seed, confidence=confidence, resample=resample)
        iqm, iqm_low, iqm_high = score_interval(scores, "iqm", seed=seed, confidence=confidence, resample=resample)
        rows.append({**dict(zip(by, key, strict=True)), "n_seeds": scores.n_seeds, "n_episodes": scores.n_episodes,
                     "mean_m": mean, "ci_low_m": low, "ci_high_m": high,
                     "iqm_m": iqm, "iqm_ci_low_m": iqm_low, "iqm_ci_high_m": iqm_high})
    return pd.DataFrame(rows, columns=[*by, *SUMMARY_COLUMNS])
