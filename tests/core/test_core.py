"""The bottom layer: the one --set parser and atomic writes."""

import pytest

from core.atomic import atomic_path, atomic_write_text, write_json
from core.config import ConfigError, parse_overrides, split_prefixed


def test_parse_overrides_keeps_strings_and_names_the_bad_item():
    assert parse_overrides(["a.b=1", " c = x=y "]) == {"a.b": "1", "c": "x=y"}
    assert parse_overrides(None) == {}
    with pytest.raises(ConfigError, match=r"--set 'total_steps': expected KEY=VALUE, e.g. --set total_steps=2000"):
        parse_overrides(["total_steps"], example="total_steps=2000")
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        parse_overrides(["=3"])


def test_split_prefixed_routes_rae_fields():
    mine, rae = split_prefixed({"total_steps": "5", "rae.arch": "small_conv", "raex": "1"}, "rae")
    assert mine == {"total_steps": "5", "raex": "1"} and rae == {"arch": "small_conv"}


def test_atomic_path_renames_on_success_and_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "sub" / "model.zip"
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".zip" and tmp.parent == target.parent  # libraries pick formats by suffix
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("killed mid-write")
    assert target.read_bytes() == b"new"  # the old file is untouched
    assert sorted(p.name for p in target.parent.iterdir()) == ["model.zip"]  # no temporary left


def test_write_json_and_text(tmp_path):
    write_json(tmp_path / "a.json", {"b": 1, "a": (1, 2)})
    assert (tmp_path / "a.json").read_text() == '{\n  "a": [\n    1,\n    2\n  ],\n  "b": 1\n}\n'
    atomic_write_text(tmp_path / "t.txt", "héllo")
    assert (tmp_path / "t.txt").read_text(encoding="utf-8") == "héllo"


@pytest.mark.parametrize("key, value", [("rae.torch_threads", "0"), ("gaifo.device", "tpu"), ("gaifo.gamma", "2"),
                                        ("voila.policy_action", "steering"), ("gaifo.policy_action", "wheel")])
def test_a_bad_override_names_its_key_once(key, value):
    from benchmarks.experiment.config import ExperimentConfig

    with pytest.raises(ConfigError) as err:
        ExperimentConfig().override(key, value)
    assert str(err.value).count(key) == 1, str(err.value)


def test_an_option_added_later_keeps_old_hashes_while_at_its_default():
    import dataclasses

    from benchmarks.experiment.config import ExperimentConfig
    from core.config import Config, added_later

    @dataclasses.dataclass
    class Old(Config):
        a: int = 1

    @dataclasses.dataclass
    class New(Config):
        a: int = 1
        b: float = added_later(0.0)

    assert New().hash_dict() == Old().hash_dict() == {"a": 1}
    assert New(b=0.5).hash_dict() == {"a": 1, "b": 0.5}
    assert New().to_dict() == {"a": 1, "b": 0.0}  # saved configs still name every field
    config = ExperimentConfig()
    before = config.content_hash()
    config.override("gaifo.disc_input_noise_std", "0.5")  # an added_later field
    assert config.content_hash() != before
    config.override("gaifo.disc_input_noise_std", "0")
    assert config.content_hash() == before
    config.override("voila.policy_action", "controls")  # the policy input's slot, also added later
    assert config.content_hash() != before
    config.override("voila.policy_action", "action")
    assert config.content_hash() == before
