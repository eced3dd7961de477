"""2-D lidar range scan by pybullet ray casting (``rayTestBatch``), for the paper's VOILA-lidar variant.

Paper, section V-B (Karnan et al., ICRA 2022): the Jackal's policy can read a lidar range scan instead of
the camera while the reward still reads camera frames. Defaults follow a Jackal-mounted Hokuyo UST-10LX:
270 deg field of view, 10 m range. Beam 0 points ``fov_deg / 2`` to the right of the heading and the
beams sweep counter-clockwise (left) in equal steps. Rays only see bodies with a collision shape (walls,
doors, furniture), not decals (posters) or the floor and ceiling.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pybullet

from core.config import Config, require


@dataclasses.dataclass
class LidarConfig(Config):
    """A planar scanning range finder."""

    n_beams: int = 64
    """Number of beams across the field of view."""
    fov_deg: float = 270.0
    """Angular field of view [deg], centred on the heading."""
    range_max_m: float = 10.0
    """Reading where no surface is hit [m]."""
    range_min_m: float = 0.05
    """Rays start this far from the scanner centre [m] (its own housing)."""
    height_m: float = 0.3
    """Scan plane above the ground [m] (Jackal top plate + scanner)."""

    def validate(self) -> None:
        require(1 <= self.n_beams <= 16384, f"LidarConfig.n_beams={self.n_beams}: use 1..16384 (rayTestBatch limit)")
        require(0.0 < self.fov_deg <= 360.0, f"LidarConfig.fov_deg={self.fov_deg}: use 0 < fov <= 360")
        require(0.0 <= self.range_min_m < self.range_max_m, "LidarConfig: need 0 <= range_min_m < range_max_m")
        require(self.height_m > 0.0, f"LidarConfig.height_m={self.height_m}: must be above the ground (> 0 m)")

    def beam_angles_rad(self) -> np.ndarray:
        """Beam directions relative to the heading, float64 [n_beams], right (negative) to left."""
        half = math.radians(self.fov_deg) / 2
        if self.n_beams == 1:
            return np.zeros(1)
        if self.fov_deg >= 360.0:  # a full circle: do not cast the first and last beam twice
            return np.linspace(-half, half, self.n_beams, endpoint=False)
        return np.linspace(-half, half, self.n_beams)


def scan(client_id: int, x_m: float, y_m: float, yaw_rad: float, height_m: float, config: LidarConfig
         ) -> np.ndarray:
    """Ranges float32 [n_beams] from (x_m, y_m) at ``height_m`` facing ``yaw_rad``; misses read range_max_m."""
    angles = yaw_rad + config.beam_angles_rad()
    directions = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    centre = np.array([x_m, y_m, height_m])
    starts = centre + config.range_min_m * directions
    ends = centre + config.range_max_m * directions
    results = pybullet.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=client_id)
    span = config.range_max_m - config.range_min_m
    # hit fraction runs from the ray start (range_min) to its end (range_max); -1 body id is a miss
    ranges = np.array([config.range_min_m + r[2] * span if r[0] >= 0 else config.range_max_m for r in results],
                      np.float32)
    return ranges
