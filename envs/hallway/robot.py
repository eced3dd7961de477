"""Jackal-like differential-drive robot: unicycle kinematics and a 2-D footprint collision check.

Controls are normalised (turn rate, forward speed) in [-1, 1] (the env's actions change them by bounded
steps, the road tracks' convention): turn rate = c0 * max_turn_rate (positive turns left, counter-
clockwise), speed = c1 * max_speed for c1 >= 0 and c1 * max_reverse for c1 < 0.

Collisions use 2-D footprint geometry rather than a pybullet robot body: every solid hallway prim is a
vertical extrusion standing on the floor (walls, doors, furniture), so the planar test is exact for this
world, needs no client, and keeps a robot body out of the camera's view and the lidar's rays. Boxes are
oriented rectangles (separating-axis test), cylinders circles. Steps are sub-sampled so a 2 m/s robot
cannot pass through a 0.1 m wall.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from core.config import Config, require
from envs.scene.builder import Prim


@dataclasses.dataclass
class JackalConfig(Config):
    """Size and limits of the robot (Clearpath Jackal: 508 x 430 mm, 2.0 m/s)."""

    half_length_m: float = 0.254
    """Half the footprint length along the heading [m]."""
    half_width_m: float = 0.215
    """Half the footprint width [m]."""
    max_speed_mps: float = 2.0
    """Forward speed at control c1 = +1 [m/s]."""
    max_reverse_mps: float = 0.5
    """Reverse speed at control c1 = -1 [m/s]."""
    max_turn_rate_radps: float = 2.0
    """Turn rate at control c0 = +-1 [rad/s]."""
    collision_substep_m: float = 0.08
    """Longest straight move between two collision checks [m] (thinner than any wall)."""

    def validate(self) -> None:
        require(self.half_length_m > 0 and self.half_width_m > 0, "JackalConfig: footprint half sizes must be > 0 m")
        require(self.max_speed_mps > 0 and self.max_reverse_mps >= 0, "JackalConfig: max_speed_mps must be > 0")
        require(self.max_turn_rate_radps > 0, "JackalConfig: max_turn_rate_radps must be > 0")
        require(self.collision_substep_m > 0, "JackalConfig: collision_substep_m must be > 0")


def speed_mps(control: float, config: JackalConfig) -> float:
    """Forward speed [m/s] for the normalised speed control in [-1, 1]."""
    c = float(np.clip(control, -1.0, 1.0))
    return c * (config.max_speed_mps if c >= 0 else config.max_reverse_mps)


def speed_control(speed: float, config: JackalConfig) -> float:
    """Inverse of :func:`speed_mps`."""
    return speed / config.max_speed_mps if speed >= 0 else speed / max(config.max_reverse_mps, 1e-9)


def integrate(pose: np.ndarray, v_mps: float, omega_radps: float, dt_s: float) -> np.ndarray:
    """Exact unicycle motion over ``dt_s`` at constant speed and turn rate; pose float64 [3]."""
    x, y, yaw = (float(v) for v in pose)
    if abs(omega_radps) < 1e-9:
        x += v_mps * dt_s * math.cos(yaw)
        y += v_mps * dt_s * math.sin(yaw)
    else:
        r = v_mps / omega_radps
        x += r * (math.sin(yaw + omega_radps * dt_s) - math.sin(yaw))
        y -= r * (math.cos(yaw + omega_radps * dt_s) - math.cos(yaw))
    yaw = math.atan2(math.sin(yaw + omega_radps * dt_s), math.cos(yaw + omega_radps * dt_s))
    return np.array([x, y, yaw], np.float64)


class FootprintCollider:
    """Planar collision test of the robot rectangle against the solid prims of a floor."""

    def __init__(self, prims: list[Prim] | tuple[Prim, ...], config: JackalConfig):
        self.config = config
        boxes = [p for p in prims if p.solid and p.kind == "box"]
        circles = [p for p in prims if p.solid and p.kind != "box"]
        self.box_tags = [p.tag for p in boxes]
        self.circle_tags = [p.tag for p in circles]
        self._box_c = np.array([p.position_m[:2] for p in boxes], np.float64).reshape(-1, 2)
        self._box_e = np.array([p.size_m[:2] for p in boxes], np.float64).reshape(-1, 2)
        yaw = np.array([p.yaw_rad for p in boxes], np.float64)
        self._box_u = np.stack([np.cos(yaw), np.sin(yaw)], axis=1)  # [B, 2] first axis
        self._box_v = np.stack([-np.sin(yaw), np.cos(yaw)], axis=1)  # [B, 2] second axis
        self._box_r = np.linalg.norm(self._box_e, axis=1)
        # a box's own half extent on its own two axes does not depend on the robot: once per floor
        self._box_r_on_u = self._half_extent_on(self._box_u)  # [B]
        self._box_r_on_v = self._half_extent_on(self._box_v)  # [B]
        self._circ_c = np.array([p.position_m[:2] for p in circles], np.float64).reshape(-1, 2)
        self._circ_r = np.array([p.size_m[0] for p in circles], np.float64)
        self._robot_r = math.hypot(config.half_length_m, config.half_width_m)

    def hits(self, pose: np.ndarray) -> list[str]:
        """Tags of the solid prims the robot footprint at ``pose`` (x, y, yaw) overlaps."""
        x, y, yaw = (float(v) for v in pose)
        p = np.array([x, y])
        a, b = self.config.half_length_m, self.config.half_width_m
        ru = np.array([math.cos(yaw), math.sin(yaw)])
        rv = np.array([-math.sin(yaw), math.cos(yaw)])
        out: list[str] = []
        if len(self._box_c):
            d = self._box_c - p
            near = np.linalg.norm(d, axis=1) <= self._robot_r + self._box_r
            separated = ~near
            for axis in (ru[None, :], rv[None, :], self._box_u, self._box_v):
                axis = np.broadcast_to(axis, d.shape)
                r_robot = a * np.abs(axis @ ru) + b * np.abs(axis @ rv)
                r_box = (self._box_e[:, 0] * np.abs(np.sum(axis * self._box_u, axis=1))
                         + self._box_e[:, 1] * np.abs(np.sum(axis * self._box_v, axis=1)))
                separated |= np.abs(np.sum(d * axis, axis=1)) > r_robot + r_box
            out.extend(self.box_tags[i] for i in np.flatnonzero(~separated))
        if len(self._circ_c):
            d = self._circ_c - p
            local = np.stack([d @ ru, d @ rv], axis=1)
            clamped = np.clip(local, [-a, -b], [a, b])
            inside = np.linalg.norm(local - clamped, axis=1) < self._circ_r
            out.extend(self.circle_tags[i] for i in np.flatnonzero(inside))
        return out

    def collides(self, pose: np.ndarray) -> bool:
        return bool(self.hits(pose))

    def _half_extent_on(self, axis: np.ndarray) -> np.ndarray:
        """Each box's half extent projected on its own ``axis`` float [B, 2] -> float [B]."""
        e, bu, bv = self._box_e, self._box_u, self._box_v
        return (e[:, 0] * np.abs(_dot(axis, bu))
                + e[:, 1] * np.abs(_dot(axis, bv)))

    def collides_many(self, poses: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`collides`: poses float [N, 3] -> bool [N].

        Separating-axis test of every (pose, nearby box) pair on the four axes (the robot's two, the
        box's two). Each projection is formed once and shared by the axes that need it (a dot product
        of 2-vectors, x0 * y0 + x1 * y1, is the same number whichever vector is the axis), so the
        verdicts are those of the test written axis by axis, with a fraction of its array passes.
        """
        poses = np.asarray(poses, np.float64).reshape(-1, 3)
        a, b = self.config.half_length_m, self.config.half_width_m
        cos, sin = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        ru = np.stack([cos, sin], axis=1)[:, None, :]  # [N, 1, 2]
        rv = np.stack([-sin, cos], axis=1)[:, None, :]
        hit = np.zeros(len(poses), bool)
        # broad phase: only prims that can reach the bounding circle of all poses
        centre = poses[:, :2].mean(axis=0)
        reach = float(_norm(poses[:, :2] - centre).max()) + self._robot_r
        boxes = np.flatnonzero(_norm(self._box_c - centre) <= reach + self._box_r)
        circles = np.flatnonzero(_norm(self._circ_c - centre) <= reach + self._circ_r)
        if len(boxes):
            hit |= self._boxes_hit(poses, ru, rv, boxes)
        if len(circles):
            d = self._circ_c[circles][None] - poses[:, None, :2]  # [N, C, 2]
            local = np.stack([_dot(d, ru), _dot(d, rv)], axis=2)
            clamped = np.clip(local, [-a, -b], [a, b])
            hit |= (_norm(local - clamped) < self._circ_r[circles][None]).any(axis=1)
        return hit

    def _boxes_hit(self, poses: np.ndarray, ru: np.ndarray, rv: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Whether each pose overlaps any of ``boxes`` (int [B] indices): poses float [N, 3], robot axes
        ru, rv float [N, 1, 2] -> bool [N]."""
        a, b = self.config.half_length_m, self.config.half_width_m
        d = self._box_c[boxes][None] - poses[:, None, :2]  # [N, B, 2]
        e = self._box_e[boxes][None]  # [1, B, 2]
        bu, bv = self._box_u[boxes][None], self._box_v[boxes][None]  # [1, B, 2]
        uu, uv, vu, vv = _dot(ru, bu), _dot(ru, bv), _dot(rv, bu), _dot(rv, bv)  # robot axis . box axis [N, B]
        ru_ru, ru_rv, rv_rv = _dot(ru, ru), _dot(ru, rv), _dot(rv, rv)  # [N, 1]
        # on each axis: |centre distance| > robot's half extent + box's half extent means separated
        separated = np.abs(_dot(d, ru)) > (a * np.abs(ru_ru) + b * np.abs(ru_rv)) + (
            e[..., 0] * np.abs(uu) + e[..., 1] * np.abs(uv))
        separated |= np.abs(_dot(d, rv)) > (a * np.abs(ru_rv) + b * np.abs(rv_rv)) + (
            e[..., 0] * np.abs(vu) + e[..., 1] * np.abs(vv))
        separated |= np.abs(_dot(d, bu)) > (a * np.abs(uu) + b * np.abs(vu)) + self._box_r_on_u[boxes][None]
        separated |= np.abs(_dot(d, bv)) > (a * np.abs(uv) + b * np.abs(vv)) + self._box_r_on_v[boxes][None]
        return (~separated).any(axis=1)


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Dot products of 2-vectors along the last axis, broadcast: float [..., 2] x [..., 2] -> float [...].

    x0 * y0 + x1 * y1 is the value ``np.sum(x * y, axis=-1)`` gives for two terms, without the
    temporary product array or the reduction's call overhead.
    """
    return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1]


def _norm(x: np.ndarray) -> np.ndarray:
    """Lengths of 2-vectors along the last axis: float [..., 2] -> float [...], the value of
    ``np.linalg.norm(x, axis=-1)`` (the square root of the same two-term sum)."""
    return np.sqrt(_dot(x, x))


def move(pose: np.ndarray, v_mps: float, omega_radps: float, dt_s: float, collider: FootprintCollider
         ) -> tuple[np.ndarray, bool]:
    """Advance ``pose`` by one step, checking collisions on sub-steps; stops at the last free pose on contact.

    Returns (new pose float64 [3], collided).
    """
    n = max(1, math.ceil(abs(v_mps) * dt_s / collider.config.collision_substep_m))
    sub = dt_s / n
    poses = [np.asarray(pose, np.float64)]
    for _ in range(n):
        poses.append(integrate(poses[-1], v_mps, omega_radps, sub))
    blocked = collider.collides_many(np.stack(poses[1:]))  # one vectorised check of every sub-step
    if not blocked.any():
        return poses[-1], False
    return poses[int(np.argmax(blocked))], True  # the last free pose before the first contact
