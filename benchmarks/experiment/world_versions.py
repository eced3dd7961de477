"""Declared world versions, and the golden fingerprints that keep them honest.

A world's version is the ``N`` of its gymnasium id (``voila/Road-01-v0`` -> 0), as Gymnasium and
highway-env version their environments. A results folder records the versions of its worlds and resumes
only where they are the same, so editing code that does not change what a world shows or does (a comment,
a refactor, a faster collider) orphans nothing. What keeps a version honest is a golden fingerprint per
world, committed under ``tests/envs/golden_worlds.npz``: frames rendered from the imitator's and the
demonstrator's cameras along a fixed rollout, that rollout's poses and progress, and the expert's path.
``tests/envs/test_world_versions.py`` compares every registered world with it; a change that alters a
world fails there and must bump the world's id (``-v1``) and rewrite the fingerprints:

    python -m benchmarks.experiment.world_versions --write tests/envs/golden_worlds.npz

Folders made before versions were declared recorded a hash of the ``envs/`` source instead;
:data:`LEGACY_WORLDS_CODE` maps the hashes of the committed folders to the version every world had then.
"""

from __future__ import annotations

import argparse
import io
import re
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

VERSION = re.compile(r"-v(\d+)$")

LEGACY_WORLDS_CODE = {"486593092bcb": 0}
"""``envs/`` source hashes recorded by committed folders before versions were declared -> the version
all their worlds had (every world was ``-v0``)."""

GOLDEN_PATH = Path(__file__).resolve().parents[2] / "tests" / "envs" / "golden_worlds.npz"
FINGERPRINT_PX = 32
"""Frame size of the fingerprints: enough to see a texture, a layout or a camera change."""
ROLLOUT_SEED = 20_261_221
ROLLOUT_ACTIONS = np.array([[0.0, 0.2]] * 4 + [[0.4, 0.0]] * 4 + [[-0.4, 0.1]] * 4, dtype=np.float64)
"""A fixed 12-step control sequence (steer, throttle increments): straight, left, right."""
FRAME_STEPS = (0, 6, 12)
"""Steps of the rollout whose imitator frames are kept (0 = the reset frame)."""
FRAME_MEAN_TOL = 1.5
"""Mean absolute pixel difference (0-255) a frame may show: rasterisation rounding on another CPU, not a
changed picture (a texture seed moves it by tens)."""
FRAME_PIXEL_TOL, FRAME_PIXEL_SHARE = 40, 0.02
"""At most this share of pixels may differ by more than this many levels."""
POSE_TOL = 1e-6


class UnversionedWorldError(ValueError):
    pass


def world_version(world_id: str) -> int:
    """The declared version of ``world_id``: the N of its ``-vN`` suffix."""
    match = VERSION.search(world_id)
    if match is None:
        raise UnversionedWorldError(f"world id {world_id!r} declares no version; name it like voila/Road-01-v0")
    return int(match.group(1))


def world_versions(world_ids: Sequence[str]) -> dict[str, int]:
    """{world id: declared version} of ``world_ids`` (sorted by id)."""
    return {w: world_version(w) for w in sorted(set(world_ids))}


def recorded_versions(record: dict) -> dict[str, int] | None:
    """The world versions an ``experiment.json`` record holds: its ``world_versions``, or for a folder made
    before they existed, the version its ``worlds_code`` hash maps to (:data:`LEGACY_WORLDS_CODE`) for each of
    its worlds; None when neither says (the folder cannot be matched to a version)."""
    if isinstance(record.get("world_versions"), dict):
        return {str(k): int(v) for k, v in record["world_versions"].items()}
    legacy = LEGACY_WORLDS_CODE.get(record.get("worlds_code"))
    if legacy is None:
        return None
    worlds = list(record.get("train_worlds") or []) + list(record.get("eval_worlds") or [])
    return {w: legacy for w in sorted(set(worlds))}


# -- fingerprints ------------------------------------------------------------------------------------
def fingerprint(world_id: str) -> dict[str, np.ndarray]:
    """What ``world_id`` shows and does, as arrays: ``frames`` uint8 [3, P, P, 3] from the imitator's camera
    at :data:`FRAME_STEPS` of the fixed rollout, ``demo_frame`` uint8 [P, P, 3] from the demonstrator's
    camera at its reset, ``poses`` float64 [13, 3], ``progress_m`` float64 [13], ``ends`` bool [12, 2]
    (terminated, truncated) and ``expert_xy`` float64 [N, 2] (the Hausdorff reference)."""
    import gymnasium

    import envs  # noqa: F401  (registers the worlds)
    from envs.demos import expert_trajectory
    from envs.registry import get_world

    info = get_world(world_id)
    out: dict[str, np.ndarray] = {}
    env = gymnasium.make(world_id, rig=info.demonstrator_rig, resolution=FINGERPRINT_PX)
    try:
        obs, _ = env.reset(seed=ROLLOUT_SEED)
        out["demo_frame"] = np.asarray(obs, np.uint8)
    finally:
        env.close()
    env = gymnasium.make(world_id, rig=info.imitator_rig, resolution=FINGERPRINT_PX)
    try:
        obs, step_info = env.reset(seed=ROLLOUT_SEED)
        frames, poses, progress, ends = [np.asarray(obs, np.uint8)], [step_info["pose"]], [step_info["progress_m"]], []
        for step, action in enumerate(ROLLOUT_ACTIONS, start=1):
            obs, _, terminated, truncated, step_info = env.step(action)
            poses.append(step_info["pose"])
            progress.append(step_info["progress_m"])
            ends.append((terminated, truncated))
            if step in FRAME_STEPS:
                frames.append(np.asarray(obs, np.uint8))
            if terminated or truncated:
                break
    finally:
        env.close()
    out.update(frames=np.stack(frames), poses=np.asarray(poses, np.float64),
               progress_m=np.asarray(progress, np.float64), ends=np.asarray(ends, bool).reshape(-1, 2),
               expert_xy=np.asarray(expert_trajectory(world_id), np.float64))
    return out


def differences(golden: dict[str, np.ndarray], now: dict[str, np.ndarray]) -> list[str]:
    """What differs between a world's committed fingerprint and its fingerprint now ([] = the same world)."""
    problems = []
    for name in sorted(set(golden) | set(now)):
        a, b = golden.get(name), now.get(name)
        if a is None or b is None or a.shape != b.shape:
            problems.append(f"{name}: shape {None if a is None else a.shape} -> {None if b is None else b.shape}")
        elif a.dtype == np.uint8:
            diff = np.abs(a.astype(np.int16) - b.astype(np.int16))
            share = float((diff > FRAME_PIXEL_TOL).mean())
            if diff.mean() > FRAME_MEAN_TOL or share > FRAME_PIXEL_SHARE:
                problems.append(f"{name}: mean pixel difference {diff.mean():.2f}, {share:.1%} of pixels off by "
                                f"more than {FRAME_PIXEL_TOL}")
        elif a.dtype == bool:
            if not np.array_equal(a, b):
                problems.append(f"{name}: episode ends differ")
        elif not np.allclose(a, b, rtol=0.0, atol=POSE_TOL):
            problems.append(f"{name}: up to {np.max(np.abs(a - b)):.3g} apart")
    return problems


def _key(world_id: str, name: str) -> str:
    return f"{world_id.replace('/', '__')}::{name}"


def write_golden(path: Path, world_ids: Sequence[str]) -> Path:
    """Fingerprints of ``world_ids`` into one npz at ``path`` (no pickle)."""
    from core.atomic import atomic_write_bytes

    arrays = {_key(w, name): value for w in world_ids for name, value in fingerprint(w).items()}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())
    return path


def load_golden(path: Path = GOLDEN_PATH) -> dict[str, dict[str, np.ndarray]]:
    """{world id: fingerprint} from a golden npz (world ids restored from the keys)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    with np.load(path, allow_pickle=False) as data:
        for key in data.files:
            world, name = key.split("::", 1)
            out.setdefault(world.replace("__", "/"), {})[name] = data[key]
    return out


def main(argv: list[str] | None = None) -> int:
    from core.quiet import import_quietly

    import_quietly("pybullet")
    parser = argparse.ArgumentParser(prog="python -m benchmarks.experiment.world_versions", description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", type=Path, default=None, help="write every registered world's fingerprint here")
    parser.add_argument("--check", action="store_true", help="compare every registered world with the golden file")
    args = parser.parse_args(argv)
    import envs  # noqa: F401
    from envs.registry import world_ids

    ids = world_ids()
    if args.write is not None:
        print(f"wrote {write_golden(args.write, ids)} ({len(ids)} worlds)")
        return 0
    golden, bad = load_golden(), 0
    for world in ids:
        problems = differences(golden.get(world, {}), fingerprint(world))
        bad += bool(problems)
        print(f"{world} v{world_version(world)}: " + ("; ".join(problems) if problems else "as committed"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
