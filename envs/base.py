"""Egocentric-camera gymnasium env: the domain-independent part shared by road tracks and hallways.

A subclass owns the simulator (kinematics, collisions, route) and the scene description; this class owns
the gymnasium API, rig resolution, the control integration, rendering through :mod:`envs.scene.camera`
(hand-held rig motion driven by episode time and the episode's seed), optional lidar, and the ``info``
keys every caller relies on (CONTRACTS.md).

Actions are normalised *changes* of two controls (paper, Sec. V-A: change in steering and throttle):
``controls += action * control_step`` then clipped to [-1, 1]; the subclass maps controls to physics.

Subclass hooks (all abstract unless noted):
    _scene() -> (list[Prim], Lighting)            static world, built once per pybullet client
    _sim_reset(rng) -> controls float[2]           seeded spawn near the start; returns initial controls
    _sim_step(controls float[2], dt_s) -> None      advance one step with the (normalised) controls
    _sim_status() -> (collision, offroad, route_done)
    _sim_pose() -> float64[3] (x_m, y_m, yaw_rad);  _sim_speed_mps() -> float;  _sim_progress_m() -> float
    expert_action(lateral_offset_m=0.0) -> float32[2];  reference_route_xy() -> float64[M, 2]
    _lidar_config() -> config with n_beams, range_max_m (optional; default: lidar unsupported)
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import Any

import cv2
import gymnasium
import numpy as np
from gymnasium import spaces

from envs import registry
from envs.scene import builder, camera
from envs.scene.camera import Lighting, Rig


def area_resample(frame: np.ndarray, resolution_px: int) -> np.ndarray:
    """uint8 [S, S, 3] -> uint8 [R, R, 3] (R <= S) by area averaging (cv2.INTER_AREA; no aliasing)."""
    if frame.shape[0] == resolution_px:
        return frame
    return cv2.resize(frame, (resolution_px, resolution_px), interpolation=cv2.INTER_AREA)


class EgoCameraEnv(gymnasium.Env, abc.ABC):
    """Gymnasium env whose observation is an egocentric RGB frame uint8 [R, R, 3] (or Dict with lidar)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    dt_s: float = 0.15
    """Simulation step [s]."""
    control_step: tuple[float, float] = (0.25, 0.25)
    """Largest change of each normalised control per step (action = +-1)."""

    def __init__(self, world_id: str, rig: str | Rig | Mapping[str, Any] | None = None, resolution: int = 64,
                 reward_resolution: int | None = None, lidar: bool = False, render_mode: str | None = None,
                 shadows: bool | None = None, render_resolution: int | None = None):
        self.world_id = world_id
        self.world = registry.get_world(world_id)
        # no rig given: the world's imitator rig (road "car", hallway "robot")
        self.rig = registry.get_rig(world_id, self.world.imitator_rig if rig is None else rig)
        if not isinstance(resolution, int) or not 8 <= resolution <= 1024:
            raise ValueError(f"resolution={resolution!r}: use an int number of pixels in 8..1024 (e.g. 64, 84, 128)")
        if reward_resolution is not None and (not isinstance(reward_resolution, int) or not 8 <= reward_resolution <= 1024):
            raise ValueError(f"reward_resolution={reward_resolution!r}: use None or an int in 8..1024")
        if render_resolution is not None and (not isinstance(render_resolution, int)
                                              or not max(resolution, reward_resolution or 0) <= render_resolution <= 1024):
            raise ValueError(f"render_resolution={render_resolution!r}: use None (each frame rendered at its own size) "
                             f"or an int from max(resolution, reward_resolution) to 1024")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r}: use None or 'rgb_array'")
        self.resolution = resolution
        self.reward_resolution = reward_resolution
        self.render_resolution = render_resolution
        self.lidar = bool(lidar)
        self.render_mode = render_mode
        self._shadows = shadows
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        image_space = spaces.Box(0, 255, (resolution, resolution, 3), np.uint8)
        if self.lidar:
            self.lidar_config = self._lidar_config()
            lidar_space = spaces.Box(0.0, float(self.lidar_config.range_max_m), (int(self.lidar_config.n_beams),),
                                     np.float32)
            self.observation_space = spaces.Dict({"image": image_space, "lidar": lidar_space})
        else:
            self.observation_space = image_space
        self._client: int | None = None
        self._lighting: Lighting | None = None
        self.controls = np.zeros(2, np.float64)
        self.time_s = 0.0
        self.frame_index = 0
        self.motion_seed = 0
        self._last_image: np.ndarray | None = None
        self._needs_reset = True

    # ------------------------------------------------------------------ subclass hooks
    @abc.abstractmethod
    def _scene(self) -> tuple[list[builder.Prim], Lighting]:
        """Static world primitives and lighting."""

    @abc.abstractmethod
    def _sim_reset(self, rng: np.random.Generator) -> np.ndarray:
        """Reset the simulator at a seeded spawn; return the initial normalised controls float[2]."""

    @abc.abstractmethod
    def _sim_step(self, controls: np.ndarray, dt_s: float) -> None:
        """Advance the simulator one step with normalised controls float[2] in [-1, 1]."""

    @abc.abstractmethod
    def _sim_status(self) -> tuple[bool, bool, bool]:
        """(collision, offroad, route_done) for the current state."""

    @abc.abstractmethod
    def _sim_pose(self) -> np.ndarray:
        """Current pose float64[3] = (x_m, y_m, yaw_rad)."""

    @abc.abstractmethod
    def _sim_speed_mps(self) -> float:
        """Current forward speed [m/s]."""

    @abc.abstractmethod
    def _sim_progress_m(self) -> float:
        """Distance travelled along the route [m]."""

    def _sim_hidden_state(self) -> np.ndarray:
        """Simulator state beyond pose, speed and controls that the next step depends on, float64 [K] (none here)."""
        return np.zeros(0, np.float64)

    def rest_state(self) -> np.ndarray | None:
        """Everything the next step depends on besides the action, float64 [6 + K]: pose, speed, controls and
        :meth:`_sim_hidden_state`; None when the observation also depends on time (a hand-held rig's sway, bob or
        jitter). The scene is static, so two steps that leave the same rest state and observation are a fixed
        point of a policy that is a pure function of its observation: every later step repeats them (evaluation
        fast-forwards such parked episodes, :class:`algorithms.common.evaluation.AtRestStop`)."""
        if self.rig.sway_m or self.rig.bob_m or self.rig.jitter_deg:
            return None
        return np.concatenate([np.asarray(self._sim_pose(), np.float64), [float(self._sim_speed_mps())],
                               np.asarray(self.controls, np.float64), self._sim_hidden_state()])

    @abc.abstractmethod
    def expert_action(self, lateral_offset_m: float = 0.0) -> np.ndarray:
        """Scripted expert's action float32[2] tracking the route at ``lateral_offset_m`` (privileged)."""

    @abc.abstractmethod
    def reference_route_xy(self) -> np.ndarray:
        """Nominal route float64 [M, 2] (lane centre or patrol loop)."""

    def _lidar_config(self) -> Any:
        """Lidar settings (needs ``n_beams``, ``range_max_m``); worlds without lidar keep this default."""
        raise ValueError(f"{self.world_id}: lidar=True is not supported on {self.world.domain} worlds; "
                         f"use lidar=False (hallway worlds have lidar)")

    def _lidar_height_m(self) -> float:
        """Scanner height above the ground [m]; defaults to the config's ``height_m`` or the rig height."""
        return float(getattr(self.lidar_config, "height_m", self.rig.height_m))

    # ------------------------------------------------------------------ helpers for subclasses
    def action_towards(self, target_controls: np.ndarray) -> np.ndarray:
        """The action float32[2] that moves the controls as far as one step allows towards ``target_controls``."""
        delta = (np.clip(np.asarray(target_controls, np.float64), -1, 1) - self.controls) / np.asarray(self.control_step)
        return np.clip(delta, -1.0, 1.0).astype(np.float32)

    @property
    def client_id(self) -> int:
        """The pybullet client holding this env's scene (built on first use)."""
        if self._client is None:
            self._client = builder.new_client()
            prims, self._lighting = self._scene()
            if self._shadows is not None:
                self._lighting = Lighting(**{**self._lighting.to_dict(), "shadows": bool(self._shadows)})
            self.bodies = self._build_bodies(self._client, prims)
        return self._client

    def _build_bodies(self, client_id: int, prims) -> list[int]:
        """Create the scene's bodies; a world whose primitives need other meshes overrides this."""
        return builder.build(client_id, prims)

    @property
    def lighting(self) -> Lighting:
        _ = self.client_id
        assert self._lighting is not None
        return self._lighting

    # ------------------------------------------------------------------ rendering
    def render_pose(self, pose_xyyaw, resolution_px: int | None = None, rig: str | Rig | Mapping | None = None,
                    time_s: float | None = None) -> np.ndarray:
        """The camera view uint8 [R, R, 3] at any pose (x_m, y_m, yaw_rad) without stepping, made as ``step``
        makes its frames: with ``render_resolution`` set, a frame smaller than it is the area resample of a
        render at ``render_resolution`` (so demonstrations, encoder frames and evaluation recorded through
        this env see what training sees), else a render at its own size."""
        resolution_px = resolution_px or self.resolution
        if self.render_resolution is not None and resolution_px < self.render_resolution:
            return area_resample(self._render(pose_xyyaw, self.render_resolution, rig, time_s), resolution_px)
        return self._render(pose_xyyaw, resolution_px, rig, time_s)

    def _render(self, pose_xyyaw, resolution_px: int, rig, time_s: float | None) -> np.ndarray:
        """One pybullet render uint8 [R, R, 3] of the rig's camera at the pose."""
        rig_obj = self.rig if rig is None else registry.get_rig(self.world_id, rig)
        x, y, yaw = (float(v) for v in pose_xyyaw)
        view = camera.view_matrix(x, y, yaw, rig_obj, time_s=self.time_s if time_s is None else time_s,
                                  motion_seed=self.motion_seed)
        return camera.render(self.client_id, view, rig_obj, resolution_px, self.lighting)

    def camera_frames(self, pose_xyyaw) -> tuple[np.ndarray, np.ndarray | None]:
        """(observation image uint8 [R, R, 3], reward frame uint8 [Rr, Rr, 3] or None) at a pose, as
        ``step`` makes them: each rendered at its own resolution, or, with ``render_resolution`` set,
        one render at that size area-resampled (cv2.INTER_AREA) to each."""
        wants_reward = self.reward_resolution is not None and self.reward_resolution != self.resolution
        if self.render_resolution is None:
            image = self.render_pose(pose_xyyaw)
            return image, self.render_pose(pose_xyyaw, self.reward_resolution) if wants_reward else None
        frame = self._render(pose_xyyaw, self.render_resolution, None, None)
        return area_resample(frame, self.resolution), area_resample(frame, self.reward_resolution) if wants_reward else None

    def _observe(self) -> tuple[Any, dict[str, Any]]:
        pose = self._sim_pose()
        image, reward_frame = self.camera_frames(pose)
        self._last_image = image
        extra: dict[str, Any] = {}
        if reward_frame is not None:
            extra["reward_frame"] = reward_frame
        if self.lidar:
            from envs.scene import lidar as lidar_module

            scan = lidar_module.scan(self.client_id, float(pose[0]), float(pose[1]), float(pose[2]),
                                     self._lidar_height_m(), self.lidar_config)
            scan = np.clip(np.asarray(scan, np.float32), 0.0, float(self.lidar_config.range_max_m))
            return {"image": image, "lidar": scan}, extra
        return image, extra

    def _info(self, collision: bool, offroad: bool, extra: dict[str, Any]) -> dict[str, Any]:
        return {"pose": np.asarray(self._sim_pose(), np.float64).copy(), "speed_mps": float(self._sim_speed_mps()),
                "collision": bool(collision), "offroad": bool(offroad), "progress_m": float(self._sim_progress_m()),
                "frame_index": int(self.frame_index), **extra}

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        _ = self.client_id
        self.time_s = 0.0
        self.frame_index = 0
        # hand-held motion phases come from the episode's seed stream, so a seed fixes the whole episode
        self.motion_seed = int(self.np_random.integers(0, 2**31 - 1))
        self.controls = np.clip(np.asarray(self._sim_reset(self.np_random), np.float64), -1, 1)
        self._progress_before = self._sim_progress_m()
        self._needs_reset = False
        obs, extra = self._observe()
        collision, offroad, _ = self._sim_status()
        return obs, self._info(collision, offroad, extra)

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError(f"{self.world_id}: call reset() before step() (and after an episode ends)")
        action = np.asarray(action, np.float64).reshape(-1)
        if action.shape != (2,) or not np.all(np.isfinite(action)):
            raise ValueError(f"{self.world_id}: action must be 2 finite numbers in [-1, 1], got {action!r}")
        self.controls = np.clip(self.controls + np.clip(action, -1, 1) * np.asarray(self.control_step), -1, 1)
        self._sim_step(self.controls.copy(), self.dt_s)
        self.time_s += self.dt_s
        self.frame_index += 1
        collision, offroad, route_done = self._sim_status()
        obs, extra = self._observe()
        progress = self._sim_progress_m()
        # task reward (progress along the route [m]); imitation wrappers replace it, evaluation ignores it
        reward = float(progress - self._progress_before)
        self._progress_before = progress
        terminated = bool(collision or offroad)
        truncated = bool(route_done and not terminated)
        self._needs_reset = terminated or truncated
        return obs, reward, terminated, truncated, self._info(collision, offroad, extra)

    def render(self):
        """The current camera frame uint8 [R, R, 3] (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        if self._last_image is None:
            return self.render_pose(self._sim_pose())
        return self._last_image.copy()

    def close(self) -> None:
        if self._client is not None:
            builder.close_client(self._client)
            self._client = None
        super().close()
