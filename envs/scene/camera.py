"""Camera rigs and the egocentric pybullet render (TinyRenderer, DIRECT mode, headless on CPU).

A rig is a named camera mount: height above the ground [m], pitch [deg, positive looks up], horizontal
and vertical field of view [deg], and optional hand-held motion (walking bob and sway) that a seed makes
repeatable. The viewpoint mismatch the benchmark studies is nothing more than two rigs.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pybullet

from core.config import Config, require


@dataclasses.dataclass
class Rig(Config):
    """A camera mount on a vehicle or person."""

    name: str = "custom"
    """Label used in ids, file names and tables."""
    height_m: float = 1.2
    """Camera height above the ground [m]."""
    pitch_deg: float = 0.0
    """Camera pitch [deg]; negative looks down at the road, positive up."""
    fov_deg: float = 90.0
    """Vertical field of view [deg] (frames are square, so horizontal is the same)."""
    sway_m: float = 0.0
    """Amplitude of hand-held lateral sway [m]; 0 for a rigid mount."""
    bob_m: float = 0.0
    """Amplitude of vertical walking bob [m]; 0 for a rigid mount."""
    jitter_deg: float = 0.0
    """Amplitude of hand-held yaw/pitch jitter [deg]."""
    step_hz: float = 1.8
    """Walking cadence for bob and sway [steps/s]."""

    def validate(self) -> None:
        require(0.02 <= self.height_m <= 20.0, f"rig {self.name}: height_m={self.height_m} is outside 0.02..20 m")
        require(-80.0 <= self.pitch_deg <= 80.0, f"rig {self.name}: pitch_deg={self.pitch_deg} outside -80..80")
        require(10.0 <= self.fov_deg <= 150.0, f"rig {self.name}: fov_deg={self.fov_deg} outside 10..150")
        require(min(self.sway_m, self.bob_m, self.jitter_deg) >= 0.0, f"rig {self.name}: motion amplitudes must be >= 0")

    @property
    def handheld(self) -> bool:
        return self.sway_m > 0 or self.bob_m > 0 or self.jitter_deg > 0

    def motion(self, time_s: float, seed: int) -> tuple[float, float, float, float]:
        """Hand-held offsets at ``time_s``: (lateral [m], vertical [m], yaw [rad], pitch [rad]).

        Deterministic for (time, seed): the phases come from the seed, the shape is a walking gait
        (bob at twice the sway frequency) plus a slow seeded wobble.
        """
        if not self.handheld:
            return 0.0, 0.0, 0.0, 0.0
        rng = np.random.default_rng(seed)
        phase = rng.uniform(0, 2 * math.pi, size=4)
        omega = 2 * math.pi * self.step_hz
        lateral = self.sway_m * math.sin(0.5 * omega * time_s + phase[0])
        vertical = self.bob_m * math.sin(omega * time_s + phase[1])
        yaw = math.radians(self.jitter_deg) * math.sin(0.37 * omega * time_s + phase[2])
        pitch = math.radians(self.jitter_deg) * math.sin(0.61 * omega * time_s + phase[3])
        return lateral, vertical, yaw, pitch


@dataclasses.dataclass
class Lighting(Config):
    """Directional sun/ceiling light for TinyRenderer."""

    direction: tuple[float, float, float] = (0.4, 0.3, 1.0)
    """Vector towards the light (world frame)."""
    ambient: float = 0.6
    """Ambient coefficient (0..1); lower is darker."""
    diffuse: float = 0.5
    """Diffuse coefficient (0..1)."""
    specular: float = 0.05
    """Specular coefficient (0..1)."""
    shadows: bool = True
    """Cast shadows: TinyRenderer's shadow map looks from ``direction`` at the world origin through the
    camera's frustum, so only scenes a few metres around the origin get real shadows; it cost 2.7-2.9x
    the render time on the road (``python -m benchmarks.speed render``)."""


def view_matrix(x_m: float, y_m: float, yaw_rad: float, rig: Rig, time_s: float = 0.0, motion_seed: int = 0,
                ground_z_m: float = 0.0) -> list[float]:
    """Egocentric view matrix for a vehicle at (x, y, yaw) carrying ``rig``."""
    lateral, vertical, d_yaw, d_pitch = rig.motion(time_s, motion_seed)
    yaw = yaw_rad + d_yaw
    pitch = math.radians(rig.pitch_deg) + d_pitch
    # lateral sway is perpendicular to the heading (to the left for positive values)
    eye = (x_m - lateral * math.sin(yaw_rad), y_m + lateral * math.cos(yaw_rad), ground_z_m + rig.height_m + vertical)
    forward = (math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), math.sin(pitch))
    target = tuple(e + f for e, f in zip(eye, forward, strict=True))
    return pybullet.computeViewMatrix(cameraEyePosition=eye, cameraTargetPosition=target, cameraUpVector=(0, 0, 1))


def render(client_id: int, view: list[float], rig: Rig, resolution_px: int, lighting: Lighting,
           near_m: float = 0.05, far_m: float = 120.0) -> np.ndarray:
    """Render one square RGB frame, uint8 [H, W, 3] with H = W = ``resolution_px``.

    Explicit view and projection matrices are required by TinyRenderer (else it draws blank frames).
    """
    projection = pybullet.computeProjectionMatrixFOV(fov=rig.fov_deg, aspect=1.0, nearVal=near_m, farVal=far_m)
    _, _, rgba, _, _ = pybullet.getCameraImage(
        width=resolution_px,
        height=resolution_px,
        viewMatrix=view,
        projectionMatrix=projection,
        renderer=pybullet.ER_TINY_RENDERER,
        shadow=int(lighting.shadows),
        lightDirection=list(lighting.direction),
        lightAmbientCoeff=lighting.ambient,
        lightDiffuseCoeff=lighting.diffuse,
        lightSpecularCoeff=lighting.specular,
        flags=pybullet.ER_NO_SEGMENTATION_MASK,
        physicsClientId=client_id,
    )
    frame = np.asarray(rgba, dtype=np.uint8).reshape(resolution_px, resolution_px, 4)
    return np.ascontiguousarray(frame[:, :, :3])


def segmentation(client_id: int, view: list[float], rig: Rig, resolution_px: int, near_m: float = 0.05,
                 far_m: float = 120.0) -> np.ndarray:
    """Body id per pixel, int32 [H, W] (-1 for sky): lets tests and diagnostics ask what a rig sees."""
    projection = pybullet.computeProjectionMatrixFOV(fov=rig.fov_deg, aspect=1.0, nearVal=near_m, farVal=far_m)
    _, _, _, _, seg = pybullet.getCameraImage(
        width=resolution_px, height=resolution_px, viewMatrix=view, projectionMatrix=projection,
        renderer=pybullet.ER_TINY_RENDERER, shadow=0, physicsClientId=client_id)
    return np.asarray(seg, dtype=np.int32).reshape(resolution_px, resolution_px)
