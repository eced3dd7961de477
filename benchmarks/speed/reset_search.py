"""``python -m benchmarks.speed reset-search``: VOILA's first-frame search over the whole demonstration,
today's path against the per-frame reference formulation, on the benchmark's own demonstrations.

At every episode reset the reward matches the first camera frame against every demonstration frame
(``ExpertRetriever.search_all``). Per world this records the training demonstration (the benchmark's
demo settings: 128 px, 2 frames per control step, 6 m run-up, the mismatched demonstrator rig), renders
``--spawns`` seeded resets of the imitator, and times both searches on the same frames, interleaved, in
the same process; every spawn's counts must be equal (else the command fails). The last line is the
worst world's speed-up (old / new time).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

WORLDS = {"voila/Road-01-v0": "truck", "voila/Hallway-v0": "human"}
"""Training world -> the demonstrator rig of its mismatched condition (the benchmark's main one)."""


def spawn_seeds(n_spawns: int, seed: int) -> list[int]:
    """``n_spawns`` distinct reset seeds drawn from ``seed`` (random spawns, not the diagnose's 1000..)."""
    rng = np.random.default_rng(seed)
    return [int(s) for s in rng.choice(10**6, size=n_spawns, replace=False)]


def spawn_frames(world_id: str, seeds: list[int], resolution_px: int) -> np.ndarray:
    """The imitator's first frame uint8 [S, R, R, 3] after ``reset(seed=s)`` for each seed, rendered as the
    reward sees it (its own resolution, the world's imitator rig)."""
    import gymnasium

    import envs  # noqa: F401
    from envs import registry

    rig = registry.get_rig(world_id, registry.get_world(world_id).imitator_rig)
    env = gymnasium.make(world_id, rig=rig, resolution=resolution_px)
    try:
        frames = []
        for s in seeds:
            _, info = env.reset(seed=s)
            frames.append(env.unwrapped.render_pose(info["pose"], resolution_px, rig, time_s=0.0))
        return np.stack(frames)
    finally:
        env.close()


def world_reward(world_id: str, demo_rig: str):
    """VOILA's reward (default config) on the world's cached training demonstration."""
    from algorithms.voila.reward import VoilaReward
    from envs import demos, registry

    path = demos.cached_demo(world_id, registry.get_rig(world_id, demo_rig), resolution=128, seed=0,
                             frames_per_step=2, run_up_m=6.0)
    return VoilaReward.from_demo_file(path)


def measure(world_id: str, demo_rig: str, n_spawns: int, seed: int) -> dict:
    """Median ms per first-frame search, reference vs today's, over ``n_spawns`` random spawns."""
    from algorithms.voila.retrieval import reference_match_counts

    reward = world_reward(world_id, demo_rig)
    frames = spawn_frames(world_id, spawn_seeds(n_spawns, seed), reward.config.resolution_px)
    old_ms, new_ms = [], []
    for frame in frames:
        features = reward.features(frame)
        start = time.perf_counter()
        reference = reference_match_counts(reward.detector, reward.demo, features)
        old_ms.append((time.perf_counter() - start) * 1e3)
        start = time.perf_counter()
        _, counts = reward.retriever.search_all(features)
        new_ms.append((time.perf_counter() - start) * 1e3)
        if not np.array_equal(reference, counts):
            raise SystemExit(f"reset-search: {world_id}: counts differ from the reference scan on a spawn")
    old, new = float(np.median(old_ms)), float(np.median(new_ms))
    return {"world": world_id, "demo_frames": len(reward.demo), "spawns": n_spawns,
            "demo_keypoints_mean": float(reward.demo.keypoint_counts.mean()),
            "reference_ms": old, "search_ms": new, "speedup": old / new, "counts_equal": True}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed reset-search",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--worlds", default=",".join(WORLDS), help="comma-separated training worlds")
    parser.add_argument("--spawns", type=int, default=100, help="random spawns per world")
    parser.add_argument("--seed", type=int, default=0, help="draws the spawns' reset seeds")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1: as in training)")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = parser.parse_args(argv)
    import cv2
    import torch

    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    rows = []
    for world in [w for w in args.worlds.split(",") if w]:
        if world not in WORLDS:
            parser.error(f"--worlds: {world!r} is not a training world here; valid: {', '.join(WORLDS)}")
        rows.append(measure(world, WORLDS[world], args.spawns, args.seed))
    if args.json:
        print(json.dumps({"worlds": rows, "speedup_worst": min(r["speedup"] for r in rows)}))
        return 0
    print(f"{'world':>18} {'frames':>6} {'spawns':>6} {'reference ms':>12} {'search ms':>10} {'speed-up':>8}")
    for r in rows:
        print(f"{r['world']:>18} {r['demo_frames']:>6} {r['spawns']:>6} {r['reference_ms']:>12.1f} "
              f"{r['search_ms']:>10.1f} {r['speedup']:>8.2f}")
    print(f"first-frame search speed-up, reference / today (worst world, counts equal on every spawn): "
          f"{min(r['speedup'] for r in rows):.2f}x")
    return 0
