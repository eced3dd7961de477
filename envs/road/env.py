"""Road-following env: highway-env world model, pybullet egocentric camera (Karnan et al., ICRA 2022, Sec. V-A).

Controls are (steering, throttle) in [-1, 1]; actions change them (the paper's action space). The car
spawns near the start with a seeded lateral offset and a heading error of at least
``SPAWN_HEADING_MIN_RAD``, and an episode ends when the car is off the road or wholly on the oncoming side,
so driving straight fails from every spawn (the paper: spawns are randomised "so the agent cannot trivially
solve the task by learning to drive straight without having to steer").
"""

from __future__ import annotations

import math

import numpy as np

from envs.base import EgoCameraEnv
from envs.road import scene, tracks, world
from envs.scene import boxmesh
from envs.scene.builder import Prim
from envs.scene.camera import Lighting

SPAWN_LATERAL_M = 0.5
"""Spawn offset from the lane centre is uniform in +-this [m] (0.7 in the former spawn law: with the wider
heading errors below, 0.6 m right and turned 0.2 rad right put the car's front corner on a parked car at
once)."""
SPAWN_HEADING_MIN_RAD = 0.05
SPAWN_HEADING_MAX_RAD = 0.20
"""Spawn heading error is uniform in [MIN, MAX] rad (3-11 deg), either side. Under the former law
(uniform in +-0.12 rad, so often near 0) holding the controls reached the route end in 53% of the
evaluation episodes and beat every learner (results/archive/mismatch-standard-old-spawns/). From at least
0.05 rad the uncorrected drift over a 84-109 m route is 4-22 m: into the parked cars or kerb on the right,
across the centre line on the left. Measured on the env's own spawns (reset seeds 0-39 and 1000-1039 on all
12 tracks, world model only): straight ahead reaches the end in 0% (62% off its side, 38% collisions), the
scripted expert in 100%; +-0.25 rad or a lateral offset of +-0.7 m let the expert hit cars parked beside
the spawn."""
LOOKAHEAD_M = 7.0
"""Pure-pursuit look-ahead of the scripted expert [m]."""


class RoadEnv(EgoCameraEnv):
    """One straight neighbourhood street; observation = egocentric RGB frame of the chosen rig."""

    dt_s = 0.15
    control_step = (0.25, 0.2)
    demonstrator_run_up_m: float | None = None
    """Set by ``envs.demos.record_demo``: reset then starts this far before the spawn area, centred in the
    lane and aligned with it, like a dash-cam clip already rolling when the car passes where imitators
    start (its first frames are then views from just behind every spawn). None: the seeded spawn."""

    def __init__(self, world_id: str, track: int, **kwargs):
        self.track = tracks.make_track(track)
        self.sim = world.RoadWorld(self.track)
        super().__init__(world_id, **kwargs)

    # ------------------------------------------------------------------ hooks
    def _scene(self) -> tuple[list[Prim], Lighting]:
        return scene.build_prims(self.track), scene.lighting(self.track)

    def _build_bodies(self, client_id: int, prims) -> list[int]:
        """Boxes as meshes showing the whole image per face (pybullet's own cube shows one 1/16 cell of it
        magnified 4x, so asphalt looked like repeating blocks and house fronts like flat colour), their
        faces cut into tiles of at most ``scene.TILE_EDGE_M`` (same picture, faster render)."""
        return boxmesh.build_scene(client_id, prims, max_edge_m=scene.TILE_EDGE_M)

    def _sim_reset(self, rng: np.random.Generator) -> np.ndarray:
        x = self.track.start_x_m + float(rng.uniform(-1.0, 1.0))
        lateral = float(rng.uniform(-SPAWN_LATERAL_M, SPAWN_LATERAL_M))
        side = float(rng.uniform(-1.0, 1.0))  # one draw for sign and size: the seed stream keeps its length
        heading = math.copysign(SPAWN_HEADING_MIN_RAD + abs(side) * (SPAWN_HEADING_MAX_RAD - SPAWN_HEADING_MIN_RAD),
                                side)
        if self.demonstrator_run_up_m is not None:  # drawn above all the same: the seed stream is unchanged
            x, lateral, heading = self.track.start_x_m - float(self.demonstrator_run_up_m), 0.0, 0.0
        self.sim.spawn(x, lateral, heading, world.CRUISE_SPEED_MPS)
        return np.array([0.0, self._cruise_throttle()])

    def _sim_step(self, controls: np.ndarray, dt_s: float) -> None:
        self.sim.step(float(controls[0]), float(controls[1]), dt_s)

    def _sim_status(self) -> tuple[bool, bool, bool]:
        position = self.sim.ego.position
        off_its_side = not self.sim.on_road(position) or self._wrong_side(position)
        return self.sim.collided(), off_its_side, bool(position[0] >= self.track.route_end_x_m)

    def _wrong_side(self, position) -> bool:
        """Whether the whole car is across the centre line: its centre more than half a lane plus half its width
        left of the lane centre (reported as ``offroad``, off its side of the road). Without it drifting left
        was free (the oncoming lane is empty road), which let straight driving finish half of the tracks."""
        limit_m = self.track.lane_width_m / 2 + world.EgoCar.WIDTH / 2
        return bool(self.sim.lateral_offset_m(position) > limit_m)

    def _sim_pose(self) -> np.ndarray:
        return self.sim.pose()

    def _sim_speed_mps(self) -> float:
        return float(self.sim.ego.speed)

    def _sim_progress_m(self) -> float:
        return float(self.sim.progress_m(self.sim.ego.position))

    def _sim_hidden_state(self) -> np.ndarray:
        """highway-env's crash flag and pending collision impulse (applied to the position at the next step)."""
        impact = self.sim.ego.impact
        return np.array([float(self.sim.ego.crashed), float(impact is not None),
                         *(np.zeros(2) if impact is None else np.asarray(impact, np.float64)[:2])], np.float64)

    # ------------------------------------------------------------------ expert and route
    @staticmethod
    def _cruise_throttle() -> float:
        return world.CRUISE_SPEED_MPS * world.DRAG_PER_S / world.MAX_ACCEL_MPS2

    def expert_action(self, lateral_offset_m: float = 0.0) -> np.ndarray:
        """Pure pursuit towards the lane centre shifted by ``lateral_offset_m`` [m, positive left]."""
        x, y, yaw = self.sim.pose()
        target_x = x + LOOKAHEAD_M
        target_y = self.track.ego_lane_y_m + float(lateral_offset_m)
        alpha = math.atan2(target_y - y, target_x - x) - yaw
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        # invert highway-env's bicycle model: heading rate = v sin(beta) / (L/2), beta = atan(tan(delta) / 2)
        curvature = 2.0 * math.sin(alpha) / LOOKAHEAD_M
        sin_beta = float(np.clip(curvature * world.EgoCar.LENGTH / 2, -0.99, 0.99))
        delta = math.atan(2.0 * math.tan(math.asin(sin_beta)))
        target = np.array([delta / world.MAX_STEERING_RAD, self._cruise_throttle()])
        return self.action_towards(target)

    def reference_route_xy(self) -> np.ndarray:
        xs = np.arange(self.track.start_x_m, self.track.route_end_x_m + 1e-9, 0.5)
        return np.stack([xs, np.full_like(xs, self.track.ego_lane_y_m)], axis=1)
