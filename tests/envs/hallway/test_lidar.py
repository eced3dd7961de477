"""Lidar scans against a wall at a known distance."""

import math

import numpy as np
import pytest

from core.config import ConfigError
from envs.scene import builder
from envs.scene.builder import Prim
from envs.scene.lidar import LidarConfig, scan


@pytest.fixture
def wall_client():
    client = builder.new_client()
    # wall face at x = 3.0 (centre 3.05, 0.1 m thick), 6 m wide, 2 m tall; a decal that rays must ignore
    builder.build(client, [Prim("box", (3.05, 0.0, 1.0), (0.05, 3.0, 1.0), tag="wall"),
                           Prim("box", (1.5, 0.0, 0.3), (0.01, 0.5, 0.3), tag="poster", solid=False)])
    yield client
    builder.close_client(client)


@pytest.mark.parametrize("distance_m", [0.4, 1.7, 2.9])
def test_front_beam_reads_wall_distance(wall_client, distance_m):
    config = LidarConfig(n_beams=91, fov_deg=270.0, range_max_m=10.0)
    ranges = scan(wall_client, 3.0 - distance_m, 0.0, 0.0, 0.3, config)
    assert ranges.shape == (91,) and ranges.dtype == np.float32
    front = ranges[45]  # beam 45 of 91 points straight ahead
    assert front == pytest.approx(distance_m, abs=2e-3)
    # oblique beams hit the plane at d / cos(angle) while it is in reach
    angles = config.beam_angles_rad()
    oblique = np.abs(angles) < math.atan(3.0 / distance_m) - 0.05
    np.testing.assert_allclose(ranges[oblique], distance_m / np.cos(angles[oblique]), atol=5e-3)
    assert np.all(ranges[np.abs(angles) > math.pi / 2] == pytest.approx(10.0))  # nothing behind


def test_heading_rotates_the_scan(wall_client):
    config = LidarConfig(n_beams=5, fov_deg=180.0)  # beams at -90, -45, 0, 45, 90 deg
    ranges = scan(wall_client, 1.0, 0.0, math.pi / 2, 0.3, config)  # facing +y: the wall is on the right
    assert ranges[0] == pytest.approx(2.0, abs=2e-3)
    assert ranges[2] == pytest.approx(10.0)


def test_scan_above_the_wall_misses(wall_client):
    ranges = scan(wall_client, 1.0, 0.0, 0.0, 2.5, LidarConfig(n_beams=3, fov_deg=90.0))
    assert np.all(ranges == pytest.approx(10.0))


def test_bad_lidar_config_is_rejected():
    with pytest.raises(ConfigError, match="n_beams"):
        LidarConfig(n_beams=0)
    with pytest.raises(ConfigError, match="range_max_m"):
        LidarConfig(range_min_m=5.0, range_max_m=4.0)
