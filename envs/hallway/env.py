"""Hallway patrol env: a Jackal-like robot patrols a floor clockwise (Karnan et al., ICRA 2022, Sec. V-B).

Controls are (turn rate, speed) in [-1, 1]; actions change them by bounded steps (the road tracks'
convention, :class:`envs.base.EgoCameraEnv`). ``terminated`` on collision or on leaving the patrol loop
(entering a side corridor); ``truncated`` after one lap or at the time limit. The scripted expert is a
pure-pursuit waypoint follower on the loop (the paper used ROS ``move_base`` with a map); at
intersections it takes the first right because the loop does.
"""

from __future__ import annotations

import math

import numpy as np

from envs.base import EgoCameraEnv
from envs.hallway import floors, meshes, robot
from envs.scene.lidar import LidarConfig

SPAWN_ALONG_M = 0.2
"""Spawn position along the loop is uniform in +-this around the start [m] (the paper's fixed start
state, with a small seeded spread so episodes differ)."""
SPAWN_LATERAL_M = 0.15
"""Spawn offset from the centre line is uniform in +-this [m]."""
SPAWN_HEADING_RAD = 0.1
"""Spawn heading error is uniform in +-this [rad]."""
CRUISE_SPEED_MPS = 1.2
"""Expert cruise speed [m/s]: a 50 m lap takes about 180 steps of 0.25 s."""
CORNER_SPEED_MPS = 0.5
"""Slowest expert speed, at a large heading error (corners) [m/s]."""
LOOKAHEAD_M = 1.2
"""Pure-pursuit look-ahead along the loop [m]."""
MAX_EXPERT_OFFSET_M = 0.6
"""Largest lateral offset the expert tracks [m]. Near furniture the offset shrinks further (see
:meth:`HallwayEnv.safe_offset_m`), as ``move_base`` would plan around it, so a zig-zag stays collision-free."""
OFFSET_CLEARANCE_M = (0.3, 0.12)
"""(along, across) inflation of the robot footprint [m] when checking that an offset path is free."""
OFFSET_STEP_M = 0.05
"""Resolution of the precomputed safe-offset profile along and across the loop [m]."""
OFF_LOOP_MARGIN_M = 0.3
"""The robot has left the loop (into a side corridor) once its centre is this far beyond the corridor
half-width from the centre line [m]."""


class HallwayEnv(EgoCameraEnv):
    """One hallway floor; observation = egocentric RGB frame of the rig (plus a lidar scan on request)."""

    dt_s = 0.25
    control_step = (0.25, 0.15)
    """Per-step change of (turn rate, speed) controls: 0.5 rad/s and 0.3 m/s per step (1.2 m/s^2)."""

    def __init__(self, world_id: str, variant: str, lidar_config: LidarConfig | dict | None = None, **kwargs):
        if variant not in floors.FLOORS:
            raise ValueError(f"unknown hallway variant {variant!r}; use one of {', '.join(floors.FLOORS)}")
        self.variant = variant
        self.floor = floors.FLOORS[variant]()
        self.robot_config = robot.JackalConfig()
        self.collider = robot.FootprintCollider(self.floor.prims, self.robot_config)
        if isinstance(lidar_config, dict):
            lidar_config = LidarConfig.from_dict(lidar_config)
        self._lidar = lidar_config or LidarConfig()
        self.pose = np.array(self.floor.start_pose, np.float64)
        self._collided = False
        self._speed = 0.0
        self._s_unwrapped = 0.0
        super().__init__(world_id, **kwargs)

    # ------------------------------------------------------------------ scene (whole-image textures)
    def _build_bodies(self, client_id: int, prims) -> list[int]:
        """Textured boxes as meshes showing the whole image per face (pybullet's cube shows 1/16, mirrored)."""
        return meshes.build_scene(client_id, prims)

    def _scene(self):
        return list(self.floor.prims), self.floor.lighting

    def _lidar_config(self) -> LidarConfig:
        return self._lidar

    # ------------------------------------------------------------------ simulator hooks
    def _sim_reset(self, rng: np.random.Generator) -> np.ndarray:
        route = self.floor.route
        s = float(rng.uniform(-SPAWN_ALONG_M, SPAWN_ALONG_M))
        tangent = route.tangent_at(s)
        left = np.array([-tangent[1], tangent[0]])
        xy = route.point_at(s) + left * float(rng.uniform(-SPAWN_LATERAL_M, SPAWN_LATERAL_M))
        yaw = math.atan2(tangent[1], tangent[0]) + float(rng.uniform(-SPAWN_HEADING_RAD, SPAWN_HEADING_RAD))
        self.pose = np.array([xy[0], xy[1], yaw], np.float64)
        self._collided = self.collider.collides(self.pose)
        s0 = route.project(xy)[0]
        self._s_unwrapped = s0 - route.length_m if s0 > route.length_m / 2 else s0
        self._speed = CRUISE_SPEED_MPS
        return np.array([0.0, robot.speed_control(CRUISE_SPEED_MPS, self.robot_config)])

    def _sim_step(self, controls: np.ndarray, dt_s: float) -> None:
        if self._collided:  # the paper's trainer stops the robot on contact
            return
        self._speed = robot.speed_mps(float(controls[1]), self.robot_config)
        omega = float(controls[0]) * self.robot_config.max_turn_rate_radps
        self.pose, self._collided = robot.move(self.pose, self._speed, omega, dt_s, self.collider)
        route = self.floor.route
        s = route.project(self.pose[:2])[0]
        # unwrap the loop's arc length: a step never moves more than half a lap
        delta = (s - self._s_unwrapped) % route.length_m
        if delta > route.length_m / 2:
            delta -= route.length_m
        self._s_unwrapped += delta

    def _sim_status(self) -> tuple[bool, bool, bool]:
        offroad = self.floor.route.distance_m(self.pose[:2]) > self.floor.half_width_m + OFF_LOOP_MARGIN_M
        return self._collided, bool(offroad), bool(self._s_unwrapped >= self.floor.route.length_m)

    def _sim_pose(self) -> np.ndarray:
        return self.pose.copy()

    def _sim_speed_mps(self) -> float:
        return 0.0 if self._collided else float(self._speed)

    def _sim_progress_m(self) -> float:
        return float(self._s_unwrapped)

    def _sim_hidden_state(self) -> np.ndarray:
        """The contact flag (a robot in contact no longer moves) and the unwrapped arc length [m]."""
        return np.array([float(self._collided), float(self._s_unwrapped)], np.float64)

    # ------------------------------------------------------------------ expert and route
    def expert_action(self, lateral_offset_m: float = 0.0) -> np.ndarray:
        """Pure pursuit on the loop shifted ``lateral_offset_m`` to the left [m] (clipped where unsafe)."""
        route = self.floor.route
        x, y, yaw = self.pose
        s = self._s_unwrapped + LOOKAHEAD_M
        # the robot needs a few metres to move across, so the offset must be free well ahead
        offset = self.safe_offset_m(lateral_offset_m, self._s_unwrapped - 0.3, self._s_unwrapped + 3.0)
        tangent = route.tangent_at(s)
        target = route.point_at(s) + offset * np.array([-tangent[1], tangent[0]])
        alpha = math.atan2(target[1] - y, target[0] - x) - yaw
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        distance = max(math.hypot(target[0] - x, target[1] - y), 0.3)
        speed = CORNER_SPEED_MPS + (CRUISE_SPEED_MPS - CORNER_SPEED_MPS) * max(0.0, 1.0 - abs(alpha) / 0.8)
        omega = 2.0 * speed * math.sin(alpha) / distance  # pure-pursuit curvature times speed
        target_controls = np.array([omega / self.robot_config.max_turn_rate_radps,
                                    robot.speed_control(speed, self.robot_config)])
        return self.action_towards(target_controls)

    def safe_offset_m(self, offset_m: float, s_from_m: float, s_to_m: float) -> float:
        """``offset_m`` clipped to the widest lateral offset whose path is free over arc length [s_from, s_to]."""
        if offset_m == 0.0:  # the centre line is always free (tests check the free lane)
            return 0.0
        lo, hi = self._offset_profile()
        n = len(lo)
        idx = np.arange(math.floor(s_from_m / OFFSET_STEP_M), math.ceil(s_to_m / OFFSET_STEP_M) + 1) % n
        return float(np.clip(offset_m, lo[idx].max(), hi[idx].min()))

    def _offset_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """Per arc-length sample (every OFFSET_STEP_M), the most negative and most positive free offset [m].

        An offset c is free at s when an inflated footprint at c is collision-free with the loop's heading
        at s and at s -+ 1 m (the robot still faces the old corridor while turning a corner), and so is
        every smaller offset. Built once per env (privileged map knowledge, like the paper's
        ``move_base``), lazily, because only the reference drivers use it.
        """
        if getattr(self, "_offset_limits", None) is None:
            along, across = OFFSET_CLEARANCE_M
            probe = robot.FootprintCollider(self.floor.prims, robot.JackalConfig(
                half_length_m=self.robot_config.half_length_m + along,
                half_width_m=self.robot_config.half_width_m + across))
            route = self.floor.route
            offsets = np.arange(OFFSET_STEP_M, MAX_EXPERT_OFFSET_M + 1e-9, OFFSET_STEP_M)  # [C]
            signed = np.concatenate([offsets, -offsets])  # [2C]
            n = int(math.ceil(route.length_m / OFFSET_STEP_M))
            lo, hi = np.zeros(n), np.zeros(n)
            for k in range(n):
                s = k * OFFSET_STEP_M
                tangent = route.tangent_at(s)
                left = np.array([-tangent[1], tangent[0]])
                xy = route.point_at(s)[None] + signed[:, None] * left[None]  # [2C, 2]
                yaws = [math.atan2(t[1], t[0]) for t in (route.tangent_at(s - 1.0), tangent, route.tangent_at(s + 1.0))]
                poses = np.concatenate([np.column_stack([xy, np.full(len(xy), yaw)]) for yaw in yaws])
                blocked = probe.collides_many(poses).reshape(len(yaws), len(signed)).any(axis=0)
                for part, out, sign in ((blocked[: len(offsets)], hi, 1.0), (blocked[len(offsets):], lo, -1.0)):
                    n_free = int(np.argmax(part)) if part.any() else len(part)  # free up to the first block
                    out[k] = sign * (offsets[n_free - 1] if n_free else 0.0)
            self._offset_limits = (lo, hi)
        return self._offset_limits

    def reference_route_xy(self) -> np.ndarray:
        """The patrol loop's centre line float64 [M, 2], clockwise from the start, closed (last = first)."""
        return self.floor.route.sample(0.25)
