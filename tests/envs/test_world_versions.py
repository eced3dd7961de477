"""Every world is what its declared version says: its fingerprint (frames from both cameras along a fixed
rollout, the rollout's poses and progress, the expert's path) equals the committed one.

A failure here means a change altered what a world shows or does: bump the world's id (``-vN``) so results
folders made on the old world refuse to resume, then rewrite the fingerprints with
``python -m benchmarks.experiment.world_versions --write tests/envs/golden_worlds.npz``."""

import numpy as np
import pytest

import envs  # noqa: F401
from benchmarks.experiment.world_versions import (
    GOLDEN_PATH,
    differences,
    fingerprint,
    load_golden,
    recorded_versions,
    world_version,
    world_versions,
)
from envs.registry import world_ids

GOLDEN = load_golden(GOLDEN_PATH)


@pytest.mark.parametrize("world_id", world_ids())
@pytest.mark.long  # builds and rolls every world
def test_a_world_is_the_one_its_version_declares(world_id):
    assert world_id in GOLDEN, f"{world_id} has no committed fingerprint: run python -m benchmarks.experiment.world_versions --write"
    problems = differences(GOLDEN[world_id], fingerprint(world_id))
    assert not problems, f"{world_id} changed ({'; '.join(problems)}): bump its -vN and rewrite the fingerprints"


def test_a_changed_texture_seed_is_a_changed_world(monkeypatch):
    from envs.road import tracks

    # every seeded choice of the track's look (houses, textures, furniture) drawn from another seed
    monkeypatch.setattr(tracks.TrackSpec, "rng", lambda self, purpose: np.random.default_rng([self.seed + 1, 7]))
    problems = differences(GOLDEN["voila/Road-01-v0"], fingerprint("voila/Road-01-v0"))
    assert any(p.startswith(("frames", "demo_frame")) for p in problems)


def test_versions_come_from_the_ids_and_old_folders_map_to_version_0():
    assert world_version("voila/Road-01-v0") == 0 and world_version("x/Y-v12") == 12
    with pytest.raises(ValueError, match="declares no version"):
        world_version("voila/Road-01")
    assert world_versions(["b-v1", "a-v0", "b-v1"]) == {"a-v0": 0, "b-v1": 1}
    old = {"worlds_code": "486593092bcb", "train_worlds": ["w-v0"], "eval_worlds": ["w-v0", "u-v0"]}
    assert recorded_versions(old) == {"u-v0": 0, "w-v0": 0}
    assert recorded_versions({"worlds_code": "someotherhash", "train_worlds": ["w-v0"]}) is None
    assert recorded_versions({"world_versions": {"w-v0": 0}, "worlds_code": "x"}) == {"w-v0": 0}
