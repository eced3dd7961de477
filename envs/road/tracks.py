"""Seeded track specifications: the one description both the highway-env road and the pybullet scene read.

Paper (Karnan et al., ICRA 2022, Sec. V-A): 12 straight road segments of a neighbourhood, tracks 1-2 for
training and 3-12 held out. Each :class:`TrackSpec` is one straight two-way street along +x with parking
lanes, curbs, sidewalks, parked cars (different counts, colours, gaps), cross streets, and its own light.
World frame: x along the street [m], y to the left [m], z up; the ego drives in the right-hand lane.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

N_TRACKS = 12
TRAIN_TRACKS = (1, 2)


@dataclasses.dataclass(frozen=True)
class ParkedCar:
    """A car parked in a parking lane: centre x [m], side (-1 right, +1 left), size [m], paint RGBA."""

    x_m: float
    side: int
    length_m: float
    width_m: float
    rgba: tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class TrackSpec:
    """Layout and look of one track (frozen, derived from ``seed`` by :func:`make_track`)."""

    index: int
    seed: int
    length_m: float
    """Street length along x [m]; the route runs from ``start_x_m`` to ``length_m - end_margin_m``."""
    lane_width_m: float
    parking_width_m: float
    sidewalk_width_m: float
    intersections_x_m: tuple[float, ...]
    """Centres of the cross streets [m along x]."""
    intersection_width_m: float
    parked_cars: tuple[ParkedCar, ...]
    obstacles_xy_m: tuple[tuple[float, float], ...]
    """Small obstacles (bins, cones) standing in the parking lane."""
    sun_azimuth_deg: float
    sun_elevation_deg: float
    ambient: float
    diffuse: float
    start_x_m: float = 4.0
    end_margin_m: float = 6.0

    @property
    def ego_lane_y_m(self) -> float:
        """Centre line of the driving (right-hand) lane [m]."""
        return -self.lane_width_m / 2

    @property
    def road_half_width_m(self) -> float:
        """Kerb-to-centre distance [m]: one driving lane plus one parking lane."""
        return self.lane_width_m + self.parking_width_m

    @property
    def route_end_x_m(self) -> float:
        return self.length_m - self.end_margin_m

    @property
    def sun_direction(self) -> tuple[float, float, float]:
        az, el = math.radians(self.sun_azimuth_deg), math.radians(self.sun_elevation_deg)
        return (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))

    def in_intersection(self, x_m: float, margin_m: float = 0.0) -> bool:
        """Whether ``x_m`` lies within a cross street (widened by ``margin_m``)."""
        half = self.intersection_width_m / 2 + margin_m
        return any(abs(x_m - c) <= half for c in self.intersections_x_m)

    def rng(self, purpose: str) -> np.random.Generator:
        """A generator for one purpose (``"houses"``, ``"textures"``...), independent of the others."""
        return np.random.default_rng([self.seed, sum(ord(c) * 31**i for i, c in enumerate(purpose)) % 2**31])


def make_track(index: int) -> TrackSpec:
    """The spec of track ``index`` (1..12), fully determined by the index."""
    if not 1 <= index <= N_TRACKS:
        raise ValueError(f"track index {index} is outside 1..{N_TRACKS}")
    seed = 1000 + 7919 * index
    rng = np.random.default_rng(seed)
    length = float(rng.uniform(90.0, 115.0))
    width = float(rng.uniform(9.0, 12.0))
    n_cross = int(rng.integers(0, 3)) if index > 1 else 1  # track 1 keeps one crossing so training sees one
    crossings: list[float] = []
    for _ in range(n_cross):
        for _try in range(20):
            x = float(rng.uniform(25.0, length - 25.0))
            if all(abs(x - c) > width + 20.0 for c in crossings):
                crossings.append(x)
                break
    spec_wo_cars = TrackSpec(index=index, seed=seed, length_m=length, lane_width_m=3.5,
                             parking_width_m=float(rng.uniform(2.3, 2.7)), sidewalk_width_m=float(rng.uniform(2.0, 3.2)),
                             intersections_x_m=tuple(sorted(crossings)), intersection_width_m=width, parked_cars=(),
                             obstacles_xy_m=(), sun_azimuth_deg=float(rng.uniform(0, 360)),
                             sun_elevation_deg=float(rng.uniform(25, 70)), ambient=float(rng.uniform(0.45, 0.7)),
                             diffuse=float(rng.uniform(0.35, 0.6)))
    cars: list[ParkedCar] = []
    obstacles: list[tuple[float, float]] = []
    park_y = spec_wo_cars.lane_width_m + spec_wo_cars.parking_width_m / 2
    density = rng.uniform(0.25, 0.7)  # how full the kerbs are: differs per track
    for side in (-1, 1):
        x = float(rng.uniform(2.0, 10.0))
        max_cars = int(rng.integers(3, 8))  # keeps the scene near 150 bodies (render speed)
        n_side = 0
        while x < length - 3.0 and n_side < max_cars:
            car_length = float(rng.uniform(3.9, 5.0))
            centre = x + car_length / 2
            if not spec_wo_cars.in_intersection(centre, margin_m=car_length / 2 + 2.0):
                if rng.random() < density:
                    paint = rng.uniform(0.05, 0.95, size=3)
                    cars.append(ParkedCar(centre, side, car_length, float(rng.uniform(1.7, 1.95)),
                                          (float(paint[0]), float(paint[1]), float(paint[2]), 1.0)))
                    n_side += 1
                elif rng.random() < 0.15:
                    obstacles.append((centre, side * (park_y + 0.5)))
            x += car_length + float(rng.uniform(0.8, 4.0)) + float(rng.exponential(6.0))
    return dataclasses.replace(spec_wo_cars, parked_cars=tuple(cars), obstacles_xy_m=tuple(obstacles))


def split_of(index: int) -> str:
    return "train" if index in TRAIN_TRACKS else "heldout"
