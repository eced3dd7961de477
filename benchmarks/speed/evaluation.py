"""Evaluation throughput: one policy env per world, reset per seed, vs a fresh env per episode, same process.

    python -m benchmarks.speed evaluation [--episodes 6] [--max-steps 100] [--rounds 2]

A learned cell evaluates its policy on every world of its suite from the common spawn list (``standard``:
12 road worlds x 10 episodes). Each episode needs the policy env (world, camera, encoder, history
wrappers); building it costs a pybullet client and the world's scene at its first reset. The harness builds
it once per world (:func:`algorithms.common.evaluation.evaluate_on_seeds`); the baseline is the old way,
one env per episode. Both roll out the same zero-action policy on the same seeds (so the same paths, which
is checked) through the latent history observation, on Road-01 and Hallway-v0, best of ``--rounds``
interleaved rounds by this process's CPU time. The last line is the worst ratio fresh / reused.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.speed import timing_rae_config


def _zero_policy(obs) -> np.ndarray:
    return np.zeros(2, np.float32)


def _timed(fn) -> tuple[float, list]:
    cpu = time.process_time()
    result = fn()
    return time.process_time() - cpu, result


def measure(world_id: str, episodes: int, max_steps: int, rounds: int) -> dict:
    """CPU seconds per episode with a fresh env per episode and with one env, and whether the paths agree."""
    from algorithms.common.evaluation import evaluate_on_seeds, evaluate_policy_on_world
    from algorithms.common.policy import PolicyEnvs
    from algorithms.common.rae import load_or_train_rae
    from envs.registry import get_world

    rig = get_world(world_id).imitator_rig
    encoder = load_or_train_rae([world_id], rig, timing_rae_config(), seed=0, progress=False)
    envs = PolicyEnvs(encoder=encoder, action_slot="controls")
    seeds = list(range(100, 100 + episodes))

    def fresh():
        return [evaluate_policy_on_world(_zero_policy, world_id, None, 1, seed, make_env=envs.make,
                                         max_steps=max_steps)[0] for seed in seeds]

    def reused():
        env = envs.make(world_id)
        try:
            return evaluate_on_seeds(_zero_policy, env, world_id, seeds, max_steps=max_steps)
        finally:
            env.close()

    best = {"fresh": float("inf"), "reused": float("inf")}
    paths = {}
    for _ in range(rounds):
        for name, fn in (("fresh", fresh), ("reused", reused)):
            seconds, trajectories = _timed(fn)
            best[name] = min(best[name], seconds)
            paths[name] = trajectories
    same = all(np.array_equal(a.xy, b.xy) for a, b in zip(paths["fresh"], paths["reused"], strict=True))
    steps = sum(t.length_steps for t in paths["reused"])
    return {"world": world_id, "episodes": episodes, "steps": steps, "fresh_s_per_episode": best["fresh"] / episodes,
            "reused_s_per_episode": best["reused"] / episodes, "ratio": best["fresh"] / best["reused"],
            "same_paths": same}


def main(argv: list[str]) -> int:
    import envs  # noqa: F401  (registers the worlds)

    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed evaluation", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--max-steps", type=int, default=100, help="episode cap [steps] (standard: the world's 200 / 400)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--worlds", nargs="+", default=["voila/Road-01-v0", "voila/Hallway-v0"])
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.rounds < 1 or args.max_steps < 1:
        parser.error("--episodes, --rounds and --max-steps must be at least 1")
    rows = [measure(world, args.episodes, args.max_steps, args.rounds) for world in args.worlds]
    print(f"{'world':22s} {'episodes':>8s} {'steps':>6s} {'fresh s/ep':>10s} {'reused s/ep':>11s} {'ratio':>6s} same paths")
    for r in rows:
        print(f"{r['world']:22s} {r['episodes']:8d} {r['steps']:6d} {r['fresh_s_per_episode']:10.3f} "
              f"{r['reused_s_per_episode']:11.3f} {r['ratio']:6.2f} {r['same_paths']}")
    if not all(r["same_paths"] for r in rows):
        print("error: the reused env gave other paths than fresh envs; the evaluation would not be the same")
        return 1
    print(f"ratio (fresh env per episode / one env per world, CPU time): worst {min(r['ratio'] for r in rows):.2f}x")
    return 0
