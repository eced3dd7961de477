"""Differential-drive kinematics and footprint collisions, against hand-computed geometry."""

import math

import numpy as np
import pytest

from core.config import ConfigError
from envs.hallway import robot
from envs.scene.builder import Prim

CONFIG = robot.JackalConfig()
WALL = Prim("box", (1.0, 0.0, 1.0), (0.05, 2.0, 1.0), tag="wall")  # face at x = 0.95


def test_straight_and_quarter_circle():
    np.testing.assert_allclose(robot.integrate(np.zeros(3), 1.5, 0.0, 2.0), [3.0, 0.0, 0.0], atol=1e-12)
    # v = 1 m/s, 1 rad/s for pi/2 s: a quarter of the unit circle to the left
    np.testing.assert_allclose(robot.integrate(np.zeros(3), 1.0, 1.0, math.pi / 2), [1.0, 1.0, math.pi / 2],
                               atol=1e-12)


def test_speed_mapping_round_trip_and_limits():
    assert robot.speed_mps(1.0, CONFIG) == pytest.approx(2.0)
    assert robot.speed_mps(-1.0, CONFIG) == pytest.approx(-0.5)
    assert robot.speed_mps(5.0, CONFIG) == pytest.approx(2.0)  # controls are clipped
    for v in (-0.4, 0.0, 0.7, 1.9):
        assert robot.speed_mps(robot.speed_control(v, CONFIG), CONFIG) == pytest.approx(v)


def test_box_collision_depends_on_heading():
    collider = robot.FootprintCollider([WALL], CONFIG)
    assert not collider.collides(np.array([0.69, 0.0, 0.0]))  # front at 0.944 < 0.95
    assert collider.hits(np.array([0.70, 0.0, 0.0])) == ["wall"]  # front at 0.954
    assert not collider.collides(np.array([0.70, 0.0, math.pi / 2]))  # side-on: reaches 0.915
    # rotated 45 deg the corner reaches x + (0.254 + 0.215) / sqrt(2) = x + 0.3316
    assert not collider.collides(np.array([0.61, 0.0, math.pi / 4]))
    assert collider.collides(np.array([0.63, 0.0, math.pi / 4]))


def test_cylinder_collision():
    can = Prim("cylinder", (1.0, 0.0, 0.3), (0.2, 0.2, 0.3), tag="trash_can")
    collider = robot.FootprintCollider([can], CONFIG)
    assert not collider.collides(np.array([0.5, 0.0, 0.0]))  # gap 0.8 - 0.254 - 0.2 > 0
    assert collider.hits(np.array([0.56, 0.0, 0.0])) == ["trash_can"]
    # diagonal: rectangle corner (0.254, 0.215) from the centre
    corner = np.array([0.254, 0.215])
    centre = np.array([1.0, 0.0]) - (corner + 0.21 * corner / np.linalg.norm(corner))
    assert not collider.collides(np.array([centre[0], centre[1], 0.0]))


def test_non_solid_prims_never_collide():
    poster = Prim("box", (0.0, 0.0, 0.5), (1.0, 1.0, 0.5), tag="poster", solid=False)
    assert not robot.FootprintCollider([poster], CONFIG).collides(np.zeros(3))


def test_fast_robot_does_not_tunnel_through_a_thin_wall():
    collider = robot.FootprintCollider([WALL], CONFIG)
    pose, collided = robot.move(np.zeros(3), 2.0, 0.0, 1.0, collider)  # would end at x = 2.0
    assert collided
    assert 0.95 - 0.254 - CONFIG.collision_substep_m <= pose[0] < 0.95 - 0.254


def test_bad_config_is_rejected():
    with pytest.raises(ConfigError, match="max_speed_mps"):
        robot.JackalConfig(max_speed_mps=0.0)


def test_vectorised_check_matches_single_pose_check():
    prims = [WALL, Prim("cylinder", (0.0, 1.0, 0.3), (0.2, 0.2, 0.3), tag="trash_can"),
             Prim("box", (-1.0, -1.0, 0.5), (0.3, 0.2, 0.5), yaw_rad=0.6, tag="bench")]
    collider = robot.FootprintCollider(prims, CONFIG)
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(-1.6, 1.2, 400), rng.uniform(-1.6, 1.5, 400), rng.uniform(-3.2, 3.2, 400)])
    single = np.array([collider.collides(p) for p in poses])
    np.testing.assert_array_equal(collider.collides_many(poses), single)
    assert 50 < single.sum() < 350  # both outcomes are exercised
