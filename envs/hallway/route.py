"""The patrol loop: a closed, clockwise polyline along the hallway centre lines.

Arc length ``s`` [m] runs clockwise from the start pose (s = 0) around the loop to ``length_m``.
Used for progress, the expert's waypoints, the lap end and the reference route.
"""

from __future__ import annotations

import numpy as np


def signed_area_m2(xy: np.ndarray) -> float:
    """Shoelace signed area of a closed path float [N, 2]: negative when it runs clockwise."""
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


class LoopRoute:
    """Closed polyline through ``vertices`` float [K, 2] (clockwise, first vertex = start, not repeated)."""

    def __init__(self, vertices: np.ndarray):
        vertices = np.asarray(vertices, np.float64)
        if vertices.ndim != 2 or vertices.shape[1] != 2 or len(vertices) < 3:
            raise ValueError(f"route vertices must be float [K>=3, 2], got shape {vertices.shape}")
        if signed_area_m2(vertices) >= 0:
            raise ValueError("route vertices must run clockwise (negative signed area); reverse their order")
        self.vertices = vertices
        self._starts = vertices
        self._ends = np.roll(vertices, -1, axis=0)
        seg = self._ends - self._starts
        self._seg_len = np.linalg.norm(seg, axis=1)
        self._dirs = seg / self._seg_len[:, None]
        self._cum = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self.length_m = float(self._cum[-1])

    def point_at(self, s_m: float) -> np.ndarray:
        """xy float [2] at arc length ``s_m`` (wraps around the loop)."""
        s = float(s_m) % self.length_m
        i = min(int(np.searchsorted(self._cum, s, side="right")) - 1, len(self._seg_len) - 1)
        return self._starts[i] + self._dirs[i] * (s - self._cum[i])

    def tangent_at(self, s_m: float) -> np.ndarray:
        """Unit direction float [2] of travel at ``s_m``."""
        s = float(s_m) % self.length_m
        i = min(int(np.searchsorted(self._cum, s, side="right")) - 1, len(self._seg_len) - 1)
        return self._dirs[i]

    def project(self, xy: np.ndarray) -> tuple[float, float]:
        """(arc length s [m], signed lateral offset [m], positive to the left of travel) of the nearest point."""
        p = np.asarray(xy, np.float64)
        rel = p[None, :] - self._starts
        along = np.clip(np.sum(rel * self._dirs, axis=1), 0.0, self._seg_len)
        nearest = self._starts + self._dirs * along[:, None]
        dist = np.linalg.norm(p[None, :] - nearest, axis=1)
        i = int(np.argmin(dist))
        d = self._dirs[i]
        lateral = float(d[0] * rel[i, 1] - d[1] * rel[i, 0])  # cross(dir, rel): + is left
        return float(self._cum[i] + along[i]), lateral

    def distance_m(self, xy: np.ndarray) -> float:
        """Unsigned distance [m] from ``xy`` to the loop."""
        return abs(self.project(xy)[1])

    def sample(self, spacing_m: float = 0.25) -> np.ndarray:
        """Points float [M, 2] every ``spacing_m`` from s = 0 round to the start again (closed: last = first)."""
        n = max(int(np.ceil(self.length_m / spacing_m)), len(self.vertices))
        s = np.linspace(0.0, self.length_m, n + 1)
        return np.stack([self.point_at(v) for v in s[:-1]] + [self.vertices[0]])
