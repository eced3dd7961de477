"""Evaluation throughput: one policy env per world and parked episodes fast-forwarded, against a fresh env per
episode, same process.

    python -m benchmarks.speed evaluation [--episodes 6] [--max-steps 100] [--rounds 2]

A learned cell evaluates its policy on every world of its suite from the common spawn list (``standard``:
12 road worlds x 10 episodes). Each episode needs the policy env (world, camera, encoder, history
wrappers); building it costs a pybullet client and the world's scene at its first reset. The harness builds
it once per world (:func:`algorithms.common.evaluation.evaluate_on_seeds`) and, for a deterministic policy,
ends an episode at a fixed point (:class:`algorithms.common.evaluation.AtRestStop`: the vehicle at rest with
the same observation two steps running), copying the last step to the time limit. Three variants roll out
the same policy on the same seeds, which is checked to give the same paths: ``fresh`` (an env per episode,
the old way), ``reused`` (one env), ``at_rest`` (one env, fast-forwarded). The policy steers back to centre
and brakes, reading the controls from its observation, so it parks within a few metres, as most of the
learned policies' evaluation steps do (the parked share is the policy's, so ``at_rest``'s gain is the
upper end of what a parked learner gets). Road-01 and Hallway-v0, best of ``--rounds`` interleaved rounds
by this process's CPU time. The last line is the worst ratio fresh / at_rest.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.speed import timing_rae_config


def stopping_policy(domain: str):
    """Steering back to centre and braking, a pure function of the controls in the observation's last slot:
    the road's full brake (throttle -1: the car stops and stays), the hallway's speed control to 0."""

    def policy(obs) -> np.ndarray:
        steer, throttle = np.asarray(obs, np.float64)[-2:]
        brake = -1.0 if domain == "road" else -throttle / 0.15
        return np.clip([-steer / 0.25, brake], -1, 1).astype(np.float32)

    return policy


def _timed(fn) -> tuple[float, list]:
    cpu = time.process_time()
    result = fn()
    return time.process_time() - cpu, result


VARIANTS = ("fresh", "reused", "at_rest")


def measure(world_id: str, episodes: int, max_steps: int, rounds: int) -> dict:
    """CPU seconds per episode for each of :data:`VARIANTS`, and whether their paths agree."""
    from algorithms.common.evaluation import evaluate_on_seeds, evaluate_policy_on_world
    from algorithms.common.policy import PolicyEnvs
    from algorithms.common.rae import load_or_train_rae
    from envs.registry import get_world

    world = get_world(world_id)
    rig, policy = world.imitator_rig, stopping_policy(world.domain)
    encoder = load_or_train_rae([world_id], rig, timing_rae_config(), seed=0, progress=False)
    envs = PolicyEnvs(encoder=encoder, action_slot="controls")
    seeds = list(range(100, 100 + episodes))

    def fresh():
        return [evaluate_policy_on_world(policy, world_id, None, 1, seed, make_env=envs.make,
                                         max_steps=max_steps)[0] for seed in seeds]

    def one_env(stop_at_rest: bool):
        def run():
            env = envs.make(world_id)
            try:
                return evaluate_on_seeds(policy, env, world_id, seeds, max_steps=max_steps,
                                         stop_at_rest=stop_at_rest)
            finally:
                env.close()

        return run

    runs = {"fresh": fresh, "reused": one_env(False), "at_rest": one_env(True)}
    best = dict.fromkeys(VARIANTS, float("inf"))
    paths: dict[str, list] = {}
    for _ in range(rounds):
        for name in VARIANTS:
            seconds, paths[name] = _timed(runs[name])
            best[name] = min(best[name], seconds)
    same = all(np.array_equal(a.xy, b.xy) and a.length_steps == b.length_steps
               for name in VARIANTS[1:] for a, b in zip(paths["fresh"], paths[name], strict=True))
    return {"world": world_id, "episodes": episodes, "steps": sum(t.length_steps for t in paths["fresh"]),
            "fast_forwarded": sum(t.fast_forwarded_steps for t in paths["at_rest"]),
            **{f"{name}_s_per_episode": best[name] / episodes for name in VARIANTS},
            "ratio_reused": best["fresh"] / best["reused"], "ratio": best["fresh"] / best["at_rest"],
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
    print(f"{'world':22s} {'episodes':>8s} {'steps':>6s} {'skipped':>7s} {'fresh s/ep':>10s} {'reused':>7s} "
          f"{'at rest':>7s} {'fresh/reused':>12s} {'fresh/at rest':>13s} same paths")
    for r in rows:
        print(f"{r['world']:22s} {r['episodes']:8d} {r['steps']:6d} {r['fast_forwarded']:7d} "
              f"{r['fresh_s_per_episode']:10.3f} {r['reused_s_per_episode']:7.3f} {r['at_rest_s_per_episode']:7.3f} "
              f"{r['ratio_reused']:12.2f} {r['ratio']:13.2f} {r['same_paths']}")
    if not all(r["same_paths"] for r in rows):
        print("error: the variants gave different paths; the faster evaluation would not be the same evaluation")
        return 1
    print(f"ratio (fresh env per episode / one env per world with parked episodes fast-forwarded, CPU time): "
          f"worst {min(r['ratio'] for r in rows):.2f}x")
    return 0
