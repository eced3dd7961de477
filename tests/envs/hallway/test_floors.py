"""Floor specs: perturbation touches only movable prims, the other floor differs in plan and light."""

import dataclasses
import math

import numpy as np
import pytest

from envs.hallway import floors
from envs.hallway.robot import FootprintCollider, JackalConfig


@pytest.fixture(scope="module")
def specs():
    return {name: make() for name, make in floors.FLOORS.items()}


def test_perturbed_differs_from_training_only_in_movable_prims(specs):
    train, perturbed = specs["train"].prims, specs["perturbed"].prims
    assert len(train) == len(perturbed)
    moved_tags = set()
    for a, b in zip(train, perturbed, strict=True):
        if a == b:
            continue
        assert a.movable and b.movable, f"non-movable {a.tag} changed between floors"
        # the same object, only placed differently
        assert (a.kind, a.tag, a.size_m, a.texture) == (b.kind, b.tag, b.size_m, b.texture)
        assert (a.position_m, a.yaw_rad) != (b.position_m, b.yaw_rad)
        moved_tags.add(a.tag)
    assert {"door", "trash_can", "chair", "bench", "whiteboard"} <= moved_tags
    assert specs["train"].lighting == specs["perturbed"].lighting
    np.testing.assert_array_equal(specs["train"].route.vertices, specs["perturbed"].route.vertices)


def test_perturbation_is_seeded():
    again = floors.perturbed_floor(perturb_seed=1)
    other = floors.perturbed_floor(perturb_seed=2)
    assert again.prims == floors.perturbed_floor(perturb_seed=1).prims
    assert again.prims != other.prims


def test_other_floor_differs_in_plan_and_is_dimmer(specs):
    train, other = specs["train"], specs["other"]
    assert train.route.vertices.shape != other.route.vertices.shape or not np.allclose(
        train.route.vertices, other.route.vertices)
    assert len(other.route.vertices) > len(train.route.vertices)  # the L-shaped loop has more corners
    assert other.lighting.ambient + other.lighting.diffuse < 0.7 * (train.lighting.ambient + train.lighting.diffuse)
    wall_kinds = {p.texture.kind for p in other.prims if p.tag == "wall" and p.texture}
    assert "hall_wall" not in wall_kinds  # another look, not only another plan


@pytest.mark.parametrize("name", ["train", "perturbed", "other"])
def test_scene_budget_and_unique_textures(specs, name):
    prims = specs[name].prims
    assert len(prims) <= 150, "keep floors under ~150 bodies so 84 px renders stay fast"
    textures = [p.texture for p in prims if p.texture is not None]
    assert len(set(textures)) == len(textures), "no two textured surfaces may share a texture"
    low = [p for p in prims if p.tag in ("poster", "bench", "chair", "trash_can", "cabinet") and p.position_m[2] < 0.7]
    assert len(low) >= 8, "detail low on the walls is what the 0.24 m camera sees"


@pytest.mark.parametrize("name", ["train", "perturbed", "other"])
def test_free_lane_along_the_loop(specs, name):
    """No solid prim intrudes into +-0.55 m of the centre line (the expert's lane), corners included."""
    spec = specs[name]
    probe = FootprintCollider(spec.prims, dataclasses.replace(JackalConfig(), half_length_m=0.05, half_width_m=0.55))
    for point in spec.route.sample(0.2):
        s, _ = spec.route.project(point)
        t = spec.route.tangent_at(s)
        assert not probe.hits(np.array([point[0], point[1], math.atan2(t[1], t[0])])), (name, point)


def test_route_is_clockwise_and_lap_sized(specs):
    for spec in specs.values():
        assert floors.LoopRoute(spec.route.vertices).length_m == pytest.approx(spec.route.length_m)
        assert 40.0 <= spec.route.length_m <= 60.0  # 150-250 steps at ~1.2 m/s and 0.25 s


def test_counter_clockwise_plan_is_rejected():
    plan = dataclasses.replace(floors.TRAIN_PLAN, route_vertices=floors.TRAIN_PLAN.route_vertices[::-1])
    with pytest.raises(ValueError, match="clockwise"):
        floors.build_floor(plan)
