"""The trajectory metric every score goes through: the symmetric Hausdorff distance between planar paths.

In the bottom layer so the harness (``benchmarks.analysis.metrics``), the trainers' own CLIs and the tests all
score a path the same way (scipy's ``directed_hausdorff`` both ways; no hand-written distance).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import directed_hausdorff


def as_xy(points: np.ndarray, name: str) -> np.ndarray:
    """``points`` as float64 [N, 2] of (x_m, y_m); a one-line ValueError naming ``name`` otherwise."""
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
    a = as_xy(trajectory_xy, "trajectory_xy")
    b = as_xy(expert_xy, "expert_xy")
    return float(max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0]))
