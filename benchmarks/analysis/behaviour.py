"""What a policy did on an episode, from its stored xy path: progress, completion, parking, path errors.

Hausdorff distance (:func:`benchmarks.analysis.metrics.hausdorff_m`) is the paper's metric, but it sees only the
worst point: a car that parks at the start and one that drives half the route and leaves the road can
score alike. These per-episode measures say what happened; every one is a pure function of the episode's
path ``xy`` float64 [T, 2] (x_m, y_m; the reset pose first, one point per control step) and, where needed,
the expert's path float64 [M, 2] or the world's route.

- :func:`progress_m` / :func:`completed`: distance along the route (road) or patrol loop (hallway) at the
  episode's end, measured as the env measures it (``info["progress_m"]``), and whether it reached the
  route's end / got round the loop (the env's own truncation test).
- :func:`parked`: ran to the time limit and hardly moved over its last :data:`PARKED_WINDOW_STEPS` steps.
- :func:`cross_track_m`: mean distance from each point of the path to the expert's polyline.
- :func:`ndtw`: normalized dynamic time warping against the expert path (Ilharco et al. 2019, "General
  Evaluation for Instruction Conditioned Navigation using Dynamic Time Warping"): it sees order and
  progress, where Hausdorff sees only the farthest point.
- :func:`normalised_score`: ``(random - x) / (random - oracle)`` per world: 0 at the random reference,
  1 at the oracle, comparable across worlds and splits.

:func:`episode_behaviour` computes the per-episode columns (:data:`BEHAVIOUR_COLUMNS`) a summary carries.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

PARKED_WINDOW_STEPS = 30
"""Steps at the end of a time-limit episode over which a parked policy must have stood still."""
PARKED_PATH_M = 0.5
"""Most path length [m] over the last :data:`PARKED_WINDOW_STEPS` steps of a parked episode: a mean speed
below 0.11 m/s on the road (0.15 s steps) and 0.07 m/s in the hallway (0.25 s steps), under 2% and 6% of
the experts' cruise speeds (7 and 1.2 m/s), so a slow but moving policy is not counted. Chosen on the
committed road runs, whose time-limit episodes are bimodal: 541 of 546 moved less than 0.3 m over their
last 30 steps, none between 0.3 and 0.5 m, the rest more than 0.5 m."""
NDTW_THRESHOLD_M = {"road": 3.5, "hallway": 2.2}
"""nDTW's success threshold d_th [m] per domain: one lane width on the road (3.5 m, ``TrackSpec.lane_width_m``:
a car whose path keeps within a lane of the expert's is following it) and one corridor width in the hallway
(2 x 1.1 m, ``FloorPlan.half_width_m``: a robot within the corridor the expert drives). Ilharco et al. use
3 m in Room-to-Room, about the spacing of its navigation graph's nodes: the scale below which two paths are
the same route. A path whose points stay d_th from the expert's, in order, scores exp(-1) = 0.37."""
ORACLE, RANDOM = "oracle", "random"
"""The entries :func:`normalised_score` spans: the SAC oracle (1) and the random reference (0)."""
MIN_ORACLE_GAIN_SHARE = 0.1
"""Smallest gain of the oracle over random on a world, as a share of the larger of their two means, for which
:func:`normalised_score` is defined there; below it the world's score is NaN. A span within the seeds' noise
divides every other entry's distance by almost nothing: on the hallway's other floor the oracle (13.8 m) and
random (14.0 m) nearly tie, and the suboptimal reference's 0.6 m would score 58. Every road world clears it by far
(the smallest share on the committed road suites: 0.60, Road-06)."""
BEHAVIOUR_COLUMNS = ("progress_m", "completed", "parked", "cross_track_m", "ndtw")
"""Per-episode columns of :func:`episode_behaviour`; ``completed`` and ``parked`` are 1.0 / 0.0 (NaN where
unknown) so their seed means are shares."""


# -- path geometry ------------------------------------------------------------------------------------
def path_length_m(xy: np.ndarray) -> float:
    """Length [m] of the polyline ``xy`` float [T, 2] (0 for one point)."""
    xy = np.asarray(xy, np.float64)
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def distance_to_polyline_m(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance [m] from each of ``points`` float [T, 2] to the nearest point of ``polyline`` float [M, 2]
    (its segments, not only its vertices): float [T]. A one-point polyline is that point."""
    p = np.asarray(points, np.float64)[:, None, :]  # [T, 1, 2]
    line = np.asarray(polyline, np.float64)
    if len(line) == 1:
        return np.linalg.norm(p[:, 0] - line[0], axis=1)
    a, b = line[:-1][None], line[1:][None]  # [1, M-1, 2]
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)  # repeated expert points: a zero-length segment
    t = np.clip(np.sum((p - a) * ab, axis=-1) / length2, 0.0, 1.0)  # [T, M-1]
    nearest = a + t[..., None] * ab
    return np.linalg.norm(p - nearest, axis=-1).min(axis=1)


def cross_track_m(xy: np.ndarray, expert_xy: np.ndarray) -> float:
    """Mean distance [m] from each point of the path ``xy`` [T, 2] to the expert's polyline [M, 2]."""
    return float(distance_to_polyline_m(xy, expert_xy).mean())


# -- dynamic time warping -----------------------------------------------------------------------------
def dtw_m(query_xy: np.ndarray, reference_xy: np.ndarray) -> float:
    """Exact dynamic time warping distance [m] between paths ``query_xy`` [T, 2] and ``reference_xy`` [M, 2]:
    the least sum of Euclidean point distances over monotone alignments that match both ends (Ilharco et
    al.'s DTW). Sum of plain distances, not the root of summed squares that ``dtaidistance`` and ``tslearn``
    compute, which is why this is not one of theirs.

    Row by row: with a[j] = c[i, j] + min(D[i-1, j-1], D[i-1, j]), the recurrence
    D[i, j] = min(a[j], c[i, j] + D[i, j-1]) unrolls to D[i, j] = S[j] + min_{k<=j}(a[k] - S[k]) with S the
    running sum of row i's costs, so each row is one vectorised pass (O(T M) work, O(M) memory).
    """
    q, r = np.asarray(query_xy, np.float64), np.asarray(reference_xy, np.float64)
    cost = np.linalg.norm(q[:, None, :] - r[None, :, :], axis=-1)  # [T, M]
    previous = np.full(len(r) + 1, np.inf)
    previous[0] = 0.0  # D[0, 0]: both paths start aligned
    for row in cost:
        diagonal_or_up = np.minimum(previous[:-1], previous[1:])  # D[i-1, j-1], D[i-1, j] for j = 1..M
        running = np.cumsum(row)
        current = running + np.minimum.accumulate(row + diagonal_or_up - running)
        previous = np.concatenate([[np.inf], current])
    return float(previous[-1])


def ndtw(query_xy: np.ndarray, reference_xy: np.ndarray, threshold_m: float) -> float:
    """Normalized DTW in (0, 1]: exp(-DTW(R, Q) / (|R| d_th)), R = ``reference_xy`` [M, 2] (the expert's
    path, |R| = M points), Q = ``query_xy`` [T, 2], d_th = ``threshold_m`` [m]; 1 = the same path."""
    return float(np.exp(-dtw_m(query_xy, reference_xy) / (len(reference_xy) * float(threshold_m))))


# -- progress along the world's route -----------------------------------------------------------------
def unwrapped_arc_m(arc_m: np.ndarray, loop_length_m: float) -> np.ndarray:
    """Arc lengths [T] on a closed loop (each in [0, L)) -> continuous arc lengths [T] as the hallway env
    accumulates them: the first taken in (-L/2, L/2] (a spawn just behind the start is slightly negative),
    then every step adds the shortest signed change (a step never moves half a lap)."""
    s = np.asarray(arc_m, np.float64)
    first = s[0] - loop_length_m if s[0] > loop_length_m / 2 else s[0]
    step = np.diff(s) % loop_length_m
    step = np.where(step > loop_length_m / 2, step - loop_length_m, step)
    return first + np.concatenate([[0.0], np.cumsum(step)])


@dataclass(frozen=True)
class RoadRoute:
    """A road world's route: the env's own :class:`envs.road.world.RoadWorld` (its driving lane gives
    progress) and the route's length [m] from the start to its end."""

    world: object
    length_m: float

    def progress_m(self, xy: np.ndarray) -> float:
        return float(self.world.progress_m(np.asarray(xy, np.float64)[-1]))


@dataclass(frozen=True)
class LoopProgress:
    """A hallway floor's patrol loop (:class:`envs.hallway.route.LoopRoute`, s = 0 at the start)."""

    route: object

    @property
    def length_m(self) -> float:
        return float(self.route.length_m)

    def progress_m(self, xy: np.ndarray) -> float:
        arc = np.array([self.route.project(p)[0] for p in np.asarray(xy, np.float64)])
        return float(unwrapped_arc_m(arc, self.route.length_m)[-1])


@functools.cache
def world_route(world_id: str) -> RoadRoute | LoopProgress:
    """The route of a registered world, built once per world from its spec (no renderer, no pybullet
    client: the road's highway-env lanes, the hallway floor's loop). Unknown ids raise the registry's
    ``UnknownWorldError``."""
    from envs.registry import get_world

    info = get_world(world_id)
    if info.domain == "road":
        from envs.road import tracks, world

        spec = tracks.make_track(int(info.kwargs["track"]))
        return RoadRoute(world.RoadWorld(spec), spec.route_end_x_m - spec.start_x_m)
    from envs.hallway import floors

    return LoopProgress(floors.FLOORS[info.kwargs["variant"]]().route)


def progress_m(xy: np.ndarray, route: RoadRoute | LoopProgress) -> float:
    """Distance along ``route`` [m] at the end of the path ``xy`` [T, 2] (the env's ``info["progress_m"]``)."""
    return route.progress_m(xy)


def completed(progress: float, route: RoadRoute | LoopProgress) -> bool:
    """Whether an episode that ended at ``progress`` [m] reached the route's end (road) or got round the
    loop (hallway): the env's own end-of-route test."""
    return bool(progress >= route.length_m)


def parked(xy: np.ndarray, length_steps: int, time_limit_steps: int,
           window_steps: int = PARKED_WINDOW_STEPS, max_path_m: float = PARKED_PATH_M) -> bool:
    """Whether an episode ran to the time limit (``length_steps >= time_limit_steps``) and moved less than
    ``max_path_m`` [m] of path over its last ``window_steps`` steps. xy: float [T, 2], T = length_steps + 1."""
    if length_steps < time_limit_steps:
        return False
    return path_length_m(np.asarray(xy)[-(window_steps + 1):]) < max_path_m


# -- per episode and per summary ----------------------------------------------------------------------
def episode_behaviour(xy: np.ndarray, expert_xy: np.ndarray | None, length_steps: int,
                      time_limit_steps: int | None, route: RoadRoute | LoopProgress | None,
                      ndtw_threshold_m: float | None) -> dict[str, float]:
    """:data:`BEHAVIOUR_COLUMNS` of one episode (path ``xy`` [T, 2]); NaN where its input is missing (no
    expert path, an unregistered world)."""
    nan = float("nan")
    progress = progress_m(xy, route) if route is not None else nan
    has_expert = expert_xy is not None and len(expert_xy) > 0
    return {
        "progress_m": progress,
        "completed": float(completed(progress, route)) if route is not None else nan,
        "parked": float(parked(xy, length_steps, time_limit_steps)) if time_limit_steps is not None else nan,
        "cross_track_m": cross_track_m(xy, expert_xy) if has_expert else nan,
        "ndtw": ndtw(xy, expert_xy, ndtw_threshold_m) if has_expert and ndtw_threshold_m else nan,
    }


def normalised_column(value: str) -> str:
    """``hausdorff_m`` -> ``normalised_hausdorff`` (the units cancel)."""
    return "normalised_" + (value[:-2] if value.endswith("_m") else value)


def normalised_score(summary: pd.DataFrame, value: str = "hausdorff_m", low: str = RANDOM,
                     high: str = ORACLE) -> pd.Series:
    """Per episode row, ``(low - x) / (low - high)`` of column ``value``, with ``low`` / ``high`` the world's
    mean over every episode of entry ``(low, "none")`` / ``(high, "none")`` (0 = random, 1 = the oracle;
    the sign works for metrics where lower is better and where higher is). NaN on worlds without both
    entries, or where the oracle's gain over random is under :data:`MIN_ORACLE_GAIN_SHARE` of the larger
    mean (a tie, or nearly). summary: rows with ``algorithm, condition, world`` and ``value``."""
    def world_means(entry: str) -> pd.Series:
        rows = summary[(summary["algorithm"] == entry) & (summary["condition"] == "none")]
        return rows.groupby("world")[value].mean()

    lo, hi = summary["world"].map(world_means(low)), summary["world"].map(world_means(high))
    larger = np.maximum(lo.abs(), hi.abs())
    span = (lo - hi).where(lambda d: (d != 0) & (d.abs() >= MIN_ORACLE_GAIN_SHARE * larger))
    return ((lo - summary[value]) / span).astype(np.float64).rename(normalised_column(value))


def unscored_worlds(summary: pd.DataFrame, value: str = "hausdorff_m") -> list[str]:
    """Worlds with both the random and the oracle rows whose :func:`normalised_score` is NaN all the same
    (the oracle hardly beats random there), sorted."""
    worlds = summary.loc[summary["condition"] == "none"].groupby("world")["algorithm"].agg(set)
    both = [w for w, entries in worlds.items() if {RANDOM, ORACLE} <= entries]
    score = normalised_score(summary, value)
    return sorted(w for w in both if score[summary["world"] == w].isna().all())


def has_entry(summary: pd.DataFrame, entry: str = ORACLE) -> bool:
    """Whether ``summary`` has rows of ``(entry, "none")``."""
    return bool(((summary["algorithm"] == entry) & (summary["condition"] == "none")).any())


def behaviour_frame(summary: pd.DataFrame, paths: Sequence[np.ndarray | None],
                    experts: Mapping[str, np.ndarray], limits: Mapping[str, int]) -> pd.DataFrame:
    """:data:`BEHAVIOUR_COLUMNS` for every row of ``summary`` (same index).

    paths: one path float [T, 2] per summary row, in row order (None: not stored, the row gets NaN).
    experts: world id -> expert path [M, 2]. limits: world id -> time limit [steps]. Worlds the registry
    does not know (test stand-ins) get NaN progress, completion and nDTW (its threshold is per domain).
    """
    from envs.registry import UnknownWorldError, get_world

    def route_of(world: str):
        try:
            return world_route(world), NDTW_THRESHOLD_M.get(get_world(world).domain)
        except UnknownWorldError:
            return None, None

    routes = {w: route_of(w) for w in dict.fromkeys(summary["world"])}
    rows = []
    for xy, row in zip(paths, summary.itertuples(index=False), strict=True):
        if xy is None:
            rows.append(dict.fromkeys(BEHAVIOUR_COLUMNS, float("nan")))
            continue
        route, threshold = routes[row.world]
        rows.append(episode_behaviour(xy, experts.get(row.world), int(row.length_steps), limits.get(row.world),
                                      route, threshold))
    return pd.DataFrame(rows, columns=list(BEHAVIOUR_COLUMNS), index=summary.index)
