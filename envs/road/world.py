"""The road's world model on highway-env: lanes, parked vehicles, obstacles, bicycle kinematics, collisions.

Built from a :class:`~envs.road.tracks.TrackSpec`, like the pybullet scene, so physics and picture agree.
highway-env's ``Vehicle`` integrates a kinematic bicycle model; ``handle_collisions`` gives its polygon
collision test (``crashed``); ``StraightLane.on_lane`` gives the on-road test.
"""

from __future__ import annotations

import numpy as np
from highway_env.road.lane import LineType, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle

from envs.road.tracks import TrackSpec

MAX_STEERING_RAD = 0.35
"""Front-wheel angle at full steering [rad]."""
MAX_ACCEL_MPS2 = 4.0
"""Acceleration at full throttle [m/s^2]; negative throttle brakes with the same magnitude."""
DRAG_PER_S = 0.4
"""Speed-proportional drag [1/s]: at throttle u the speed settles at u * MAX_ACCEL / DRAG (10 m/s at u=1)."""
CRUISE_SPEED_MPS = 7.0
"""Expert cruising speed and spawn speed [m/s]."""


class EgoCar(Vehicle):
    """The ego car: a highway-env bicycle-model vehicle with car-sized footprint, no reversing."""

    LENGTH = 4.4
    WIDTH = 1.8
    MAX_SPEED = 12.0
    MIN_SPEED = 0.0

    def on_state_update(self) -> None:
        """Skip highway-env's closest-lane search after every step (all lanes, 0.15 ms): it only updates
        ``lane`` / ``lane_index``, which nothing here reads (:class:`RoadWorld` asks the lanes itself)."""


def _sized(obj, length_m: float, width_m: float):
    obj.LENGTH, obj.WIDTH = length_m, width_m
    obj.diagonal = float(np.hypot(length_m, width_m))
    return obj


class RoadWorld:
    """highway-env road network of one track with its parked cars and obstacles, and the ego car."""

    def __init__(self, spec: TrackSpec):
        self.spec = spec
        net = RoadNetwork()
        half_lane, s = spec.lane_width_m / 2, spec
        c, n = LineType.CONTINUOUS, LineType.NONE
        # driving lanes (one per direction) and parking lanes on both sides
        self.ego_lane = StraightLane([0.0, -half_lane], [s.length_m, -half_lane], width=s.lane_width_m,
                                     line_types=(LineType.STRIPED, c))
        net.add_lane("start", "end", self.ego_lane)
        net.add_lane("end", "start", StraightLane([s.length_m, half_lane], [0.0, half_lane], width=s.lane_width_m,
                                                  line_types=(LineType.STRIPED, c)))
        park_y = s.lane_width_m + s.parking_width_m / 2
        net.add_lane("park_r0", "park_r1", StraightLane([0.0, -park_y], [s.length_m, -park_y],
                                                        width=s.parking_width_m, line_types=(n, n)))
        net.add_lane("park_l0", "park_l1", StraightLane([s.length_m, park_y], [0.0, park_y],
                                                        width=s.parking_width_m, line_types=(n, n)))
        for k, x in enumerate(s.intersections_x_m):  # cross streets: two lanes each, 30 m either side
            w = s.intersection_width_m / 2
            net.add_lane(f"x{k}s", f"x{k}n", StraightLane([x + w / 2, -30.0], [x + w / 2, 30.0], width=w))
            net.add_lane(f"x{k}n", f"x{k}s", StraightLane([x - w / 2, 30.0], [x - w / 2, -30.0], width=w))
        self.network = net
        self.road = Road(network=net, np_random=np.random.RandomState(spec.seed))
        for car in s.parked_cars:
            parked = Vehicle(self.road, [car.x_m, car.side * park_y], heading=0.0 if car.side < 0 else np.pi, speed=0.0)
            self.road.vehicles.append(_sized(parked, car.length_m, car.width_m))
        for x, y in s.obstacles_xy_m:
            self.road.objects.append(_sized(Obstacle(self.road, [x, y]), 0.7, 0.7))
        # parked cars and obstacles never move: their centres and half diagonals, for one vectorised
        # version of highway-env's own distance pre-check (a Python call per car was 0.2 ms a step)
        self._static = list(self.road.vehicles) + list(self.road.objects)
        self._static_xy = np.array([o.position for o in self._static], np.float64).reshape(-1, 2)
        self._static_half_diagonal = np.array([o.diagonal / 2 for o in self._static], np.float64)
        self.ego: EgoCar | None = None

    def spawn(self, x_m: float, lateral_m: float, heading_rad: float, speed_mps: float) -> EgoCar:
        """Place the ego car at (x, lane centre + lateral) with a heading; replaces any previous ego."""
        self.ego = EgoCar(self.road, self.ego_lane.position(x_m, lateral_m), heading=heading_rad, speed=speed_mps)
        return self.ego

    def step(self, steering: float, throttle: float, dt_s: float) -> None:
        """Advance the ego with normalised steering/throttle in [-1, 1] and check its collisions."""
        ego = self.ego
        accel = MAX_ACCEL_MPS2 * throttle - DRAG_PER_S * ego.speed
        ego.act({"steering": MAX_STEERING_RAD * steering, "acceleration": accel})
        ego.step(dt_s)
        ego.speed = float(np.clip(ego.speed, EgoCar.MIN_SPEED, EgoCar.MAX_SPEED))
        # parked cars never move, so only the ego's pairs matter, and only those that pass highway-env's
        # pre-check (centres closer than the half diagonals plus the step's travel): the same verdicts
        reach = ego.diagonal / 2 + self._static_half_diagonal + ego.speed * dt_s
        near = np.linalg.norm(self._static_xy - ego.position, axis=1) <= reach
        for index in np.flatnonzero(near):
            ego.handle_collisions(self._static[index], dt_s)

    # -- queries ------------------------------------------------------------------------------
    def on_road(self, xy_m) -> bool:
        """Whether a point is on any lane (driving, parking or cross street)."""
        point = np.asarray(xy_m, np.float64)
        return any(lane.on_lane(point) for lane in self.network.lanes_list())

    def lateral_offset_m(self, xy_m) -> float:
        """Signed offset from the driving lane's centre line [m] (positive to the left)."""
        return self.ego_lane.local_coordinates(np.asarray(xy_m, np.float64))[1]

    def progress_m(self, xy_m) -> float:
        """Distance along the route from its start [m]."""
        return self.ego_lane.local_coordinates(np.asarray(xy_m, np.float64))[0] - self.spec.start_x_m

    def collided(self) -> bool:
        return bool(self.ego.crashed)

    def pose(self) -> np.ndarray:
        return np.array([self.ego.position[0], self.ego.position[1], self.ego.heading], np.float64)
