"""Trajectory metrics and confidence intervals: pure functions on arrays and tidy pandas frames.

Karnan et al., ICRA 2022 (VOILA), Sec. V: imitation is scored by the Hausdorff distance between the
imitator's and the expert's trajectories (lower is better), averaged over five trials per track.

- :func:`hausdorff_m`: symmetric Hausdorff distance = max of both directed distances (scipy), metres.
- :func:`bootstrap_ci`: mean and 95% bootstrap interval of a sample (``scipy.stats.bootstrap``, seeded).
- :func:`difference_ci`: difference of two independent samples' means with a bootstrap interval.
- :func:`summarise`: one row per group (mean, interval, n) from a tidy frame with a ``hausdorff_m`` column.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.spatial.distance import directed_hausdorff
from scipy.stats import bootstrap

CI_METHOD = "percentile"
"""Bootstrap interval method. Percentile rather than scipy's default BCa: BCa is undefined (NaN plus a
warning) on the small, often tied samples a smoke or quick run produces, and percentile intervals are
easy to check by hand."""


def _as_xy(points: np.ndarray, name: str) -> np.ndarray:
    xy = np.asarray(points, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] == 0:
        raise ValueError(f"{name}: expected a non-empty float array [N, 2] of (x_m, y_m), got shape {xy.shape}")
    if not np.all(np.isfinite(xy)):
        raise ValueError(f"{name}: trajectory has NaN or infinite points; drop them before scoring")
    return xy


def hausdorff_m(trajectory_xy: np.ndarray, expert_xy: np.ndarray) -> float:
    """Symmetric Hausdorff distance [m] between two planar paths.

    trajectory_xy: float [N, 2]; expert_xy: float [M, 2], both (x_m, y_m) in the world frame.
    Returns max(d(A->B), d(B->A)) where d is scipy's directed Hausdorff distance: a policy that stops
    early is far from the expert's unvisited end (B->A), one that wanders is far from it (A->B).
    """
    a = _as_xy(trajectory_xy, "trajectory_xy")
    b = _as_xy(expert_xy, "expert_xy")
    return float(max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0]))


def bootstrap_ci(values: Sequence[float] | np.ndarray, seed: int = 0, confidence: float = 0.95,
                 n_resamples: int = 2000) -> tuple[float, float, float]:
    """(mean, low, high) of ``values`` with a seeded bootstrap interval of the mean.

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


def difference_ci(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, seed: int = 0,
                  confidence: float = 0.95, n_resamples: int = 2000) -> tuple[float, float, float]:
    """(mean(a) - mean(b), low, high): seeded bootstrap interval, a and b resampled independently.

    a: float [Na], b: float [Nb] (e.g. Hausdorff distances of two algorithms' episodes). Two constant
    samples have no spread: the interval is the difference itself.
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size == 0 or y.size == 0:
        return float("nan"), float("nan"), float("nan")
    diff = float(x.mean() - y.mean())
    if (x.size == 1 or np.all(x == x[0])) and (y.size == 1 or np.all(y == y[0])):
        return diff, diff, diff

    def mean_difference(u: np.ndarray, v: np.ndarray, axis: int = -1) -> np.ndarray:
        return np.mean(u, axis=axis) - np.mean(v, axis=axis)

    res = bootstrap((x, y), mean_difference, confidence_level=confidence, n_resamples=n_resamples,
                    method=CI_METHOD, vectorized=True, paired=False, rng=np.random.default_rng(seed))
    return diff, float(res.confidence_interval.low), float(res.confidence_interval.high)


def summarise(frame: pd.DataFrame, by: Sequence[str], value: str = "hausdorff_m", seed: int = 0,
              confidence: float = 0.95) -> pd.DataFrame:
    """Mean, bootstrap interval and count of ``value`` per group of ``by`` columns.

    frame: tidy, one row per (cell x world x episode). Returns columns ``[*by, n, mean_m, ci_low_m,
    ci_high_m]``, groups in sorted order. Episodes of all seeds in a group are pooled into one sample.
    """
    missing = [c for c in (*by, value) if c not in frame.columns]
    if missing:
        raise ValueError(f"summarise: columns {missing} are not in the frame (has {list(frame.columns)})")
    rows = []
    for key, group in frame.groupby(list(by), sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        mean, low, high = bootstrap_ci(group[value].to_numpy(), seed=seed, confidence=confidence)
        rows.append({**dict(zip(by, key, strict=True)), "n": int(group[value].notna().sum()),
                     "mean_m": mean, "ci_low_m": low, "ci_high_m": high})
    return pd.DataFrame(rows, columns=[*by, "n", "mean_m", "ci_low_m", "ci_high_m"])
