import dataclasses

import gymnasium
import pytest

from core.config import ConfigError
from envs import registry
from envs.scene.camera import Rig


def test_road_ids_and_splits():
    road = registry.world_ids(domain="road")
    assert road == [f"voila/Road-{i:02d}-v0" for i in range(1, 13)]
    assert registry.world_ids(domain="road", split="train") == ["voila/Road-01-v0", "voila/Road-02-v0"]
    assert len(registry.world_ids(domain="road", split="heldout")) == 10
    for world_id in registry.world_ids():
        assert world_id in gymnasium.registry


def test_unknown_world_lists_valid_ids():
    with pytest.raises(registry.UnknownWorldError, match="valid ids: voila/Road-01-v0") as err:
        registry.get_world("voila/Road-13-v0")
    assert isinstance(err.value, KeyError)
    assert "\n" not in str(err.value)


def test_rigs_by_name_object_and_dict():
    car = registry.get_rig("voila/Road-01-v0", "car")
    truck = registry.get_rig("voila/Road-01-v0", "truck")
    assert truck.height_m >= 2 * car.height_m
    car.height_m = 5.0  # a copy: the registry is untouched
    assert registry.get_rig("voila/Road-01-v0", "car").height_m != 5.0
    explicit = Rig(name="drone", height_m=4.0)
    assert registry.get_rig("voila/Road-01-v0", explicit) is explicit
    from_dict = registry.get_rig("voila/Road-01-v0", {"name": "low", "height_m": 0.5, "pitch_deg": 10.0})
    assert (from_dict.height_m, from_dict.pitch_deg) == (0.5, 10.0)


def test_bad_rigs_are_clear_errors():
    with pytest.raises(registry.UnknownRigError, match="valid rigs: car, truck"):
        registry.get_rig("voila/Road-01-v0", "bus")
    with pytest.raises(ConfigError, match="height_mm"):
        registry.get_rig("voila/Road-01-v0", {"height_mm": 1.0})
    with pytest.raises(ConfigError, match="height_m"):
        registry.get_rig("voila/Road-01-v0", {"height_m": -1.0})


def test_world_info_validates():
    info = registry.get_world("voila/Road-01-v0")
    with pytest.raises(ValueError, match="split"):
        dataclasses.replace(info, split="test")
    with pytest.raises(ValueError, match="not in its rigs"):
        dataclasses.replace(info, imitator_rig="robot")
