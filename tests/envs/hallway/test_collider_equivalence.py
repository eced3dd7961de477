"""FootprintCollider.collides_many against the axis-by-axis separating-axis test it replaced.

The reference below is the previous formulation (one pass per axis, every projection by ``np.sum`` of
a broadcast product, ``np.linalg.norm`` for lengths), kept here verbatim so the shared-projection
version is held to the same verdicts, pose for pose, on the training floor and on rotated boxes.
"""

import math

import numpy as np

from envs.hallway import robot
from envs.hallway.floors import training_floor
from envs.scene.builder import Prim

CONFIG = robot.JackalConfig()


def reference_collides_many(collider: robot.FootprintCollider, poses: np.ndarray) -> np.ndarray:
    """The per-axis loop: poses float [N, 3] -> bool [N]."""
    poses = np.asarray(poses, np.float64).reshape(-1, 3)
    a, b = collider.config.half_length_m, collider.config.half_width_m
    ru = np.stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])], axis=1)[:, None, :]
    rv = np.stack([-np.sin(poses[:, 2]), np.cos(poses[:, 2])], axis=1)[:, None, :]
    hit = np.zeros(len(poses), bool)
    centre = poses[:, :2].mean(axis=0)
    reach = float(np.linalg.norm(poses[:, :2] - centre, axis=1).max()) + collider._robot_r
    boxes = np.flatnonzero(np.linalg.norm(collider._box_c - centre, axis=1) <= reach + collider._box_r)
    circles = np.flatnonzero(np.linalg.norm(collider._circ_c - centre, axis=1) <= reach + collider._circ_r)
    if len(boxes):
        d = collider._box_c[boxes][None] - poses[:, None, :2]
        e = collider._box_e[boxes]
        bu, bv = collider._box_u[boxes][None], collider._box_v[boxes][None]
        separated = np.zeros(d.shape[:2], bool)
        for axis in (ru, rv, bu, bv):
            axis = np.broadcast_to(axis, d.shape)
            r_robot = a * np.abs(np.sum(axis * ru, axis=2)) + b * np.abs(np.sum(axis * rv, axis=2))
            r_box = (e[None, :, 0] * np.abs(np.sum(axis * bu, axis=2))
                     + e[None, :, 1] * np.abs(np.sum(axis * bv, axis=2)))
            separated |= np.abs(np.sum(d * axis, axis=2)) > r_robot + r_box
        hit |= (~separated).any(axis=1)
    if len(circles):
        d = collider._circ_c[circles][None] - poses[:, None, :2]
        local = np.stack([np.sum(d * ru, axis=2), np.sum(d * rv, axis=2)], axis=2)
        clamped = np.clip(local, [-a, -b], [a, b])
        hit |= (np.linalg.norm(local - clamped, axis=2) < collider._circ_r[circles][None]).any(axis=1)
    return hit


def _sub_step_runs(rng: np.random.Generator, low: np.ndarray, high: np.ndarray, n_runs: int) -> list[np.ndarray]:
    """Short runs of nearby poses (what one env step checks at once), float [4, 3] each."""
    runs = []
    for _ in range(n_runs):
        start = np.r_[rng.uniform(low, high), rng.uniform(-math.pi, math.pi)]
        runs.append(start + np.cumsum(rng.normal(0.0, [0.05, 0.05, 0.05], (4, 3)), axis=0))
    return runs


def test_same_verdicts_as_the_per_axis_loop_on_the_training_floor():
    floor = training_floor()
    collider = robot.FootprintCollider(floor.prims, CONFIG)
    centres = np.concatenate([collider._box_c, collider._circ_c])
    runs = _sub_step_runs(np.random.default_rng(0), centres.min(axis=0) - 1.0, centres.max(axis=0) + 1.0, 1500)
    fast = np.concatenate([collider.collides_many(r) for r in runs])
    slow = np.concatenate([reference_collides_many(collider, r) for r in runs])
    np.testing.assert_array_equal(fast, slow)
    assert 0.05 < slow.mean() < 0.95  # both verdicts are exercised
    # and one large batch, as the env's offset band asks for (many poses, a wide broad phase)
    poses = np.concatenate(runs[:200])
    np.testing.assert_array_equal(collider.collides_many(poses), reference_collides_many(collider, poses))


def test_same_verdicts_on_rotated_boxes_and_cylinders_near_contact():
    rng = np.random.default_rng(1)
    prims = [Prim("box", (x, y, 0.5), (sx, sy, 0.5), yaw_rad=yaw, tag=f"box{k}")
             for k, (x, y, sx, sy, yaw) in enumerate(zip(rng.uniform(-3, 3, 12), rng.uniform(-3, 3, 12),
                                                         rng.uniform(0.05, 0.8, 12), rng.uniform(0.05, 0.8, 12),
                                                         rng.uniform(-math.pi, math.pi, 12), strict=True))]
    prims += [Prim("cylinder", (x, y, 0.3), (r, r, 0.3), tag=f"can{k}")
              for k, (x, y, r) in enumerate(zip(rng.uniform(-3, 3, 4), rng.uniform(-3, 3, 4), rng.uniform(0.1, 0.4, 4),
                                                strict=True))]
    for config in (CONFIG, robot.JackalConfig(half_length_m=0.05, half_width_m=0.55)):  # also the env's probe shape
        collider = robot.FootprintCollider(prims, config)
        runs = _sub_step_runs(rng, np.array([-3.5, -3.5]), np.array([3.5, 3.5]), 1500)
        fast = np.concatenate([collider.collides_many(r) for r in runs])
        slow = np.concatenate([reference_collides_many(collider, r) for r in runs])
        np.testing.assert_array_equal(fast, slow)
        assert 0.05 < slow.mean() < 0.95
        # the single-pose check agrees too
        single = np.array([collider.collides(p) for r in runs[:300] for p in r])
        np.testing.assert_array_equal(fast[: len(single)], single)
