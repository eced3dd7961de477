"""``python -m benchmarks.speed gaifo``: GAIfO training throughput vs plain SB3 PPO, in one run.

Two comparisons, each with identical PPO settings (GaifoConfig defaults, ``--n-envs`` x ``--n-steps``):

- **same env** (the fair one): plain PPO on the env's own progress reward against GAIfO, both on
  the *same* world, camera and frozen encoder (``make_policy_env``, as ``train_gaifo`` builds it), so
  simulation, rendering and encoding are in both; what is left is GAIfO's discriminator rounds,
  reward relabelling, GAE recomputation, checkpoints and logging.
- **dummy env**: random latent-sized observations ``[z_t, z_{t-1}, a_{t-1}]`` and no rendering, so learner
  cost is all there is (the worst case for the ratio).

Ratios are baseline (PPO) steps/s over GAIfO steps/s: 1.0 = no overhead. Target: <= 1.30 (at most 30%
more time per step). Each learner runs ``--repeats`` times, interleaved with PPO; medians are reported.
``--json`` prints one JSON object (``steps_per_s``, ``ratio_vs_same_env``, ``ratio_vs_dummy_env``,
``target_ratio``, ``loadavg_1min``, and the same by this process's CPU time: ``cpu_steps_per_s``,
``ratio_vs_*_cpu``, which other jobs on a shared machine disturb far less) instead of the table.

    python -m benchmarks.speed gaifo [--env both|same|dummy] [--steps 8192] [--same-env-steps 2048]
                                     [--profile NAME] [--json]

``--profile`` (e.g. ``paper``) gives the same-env comparison that profile's RAE (architecture, resolution,
latent; its training cut to 50 steps, which does not change a step's cost) and prints last what one GAIfO
cell of the profile would take on one core: its PPO steps over GAIfO's same-env CPU steps/s.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch

from benchmarks.speed import timing_rae_config

TARGET_RATIO = 1.30
DUMMY_EPISODE_STEPS = 200


class DummyLatentEnv(gym.Env):
    """Observation float32 [2 * latent_dim + 2] of seeded noise; episodes of ``episode_steps``."""

    def __init__(self, latent_dim: int, episode_steps: int = 200):
        n = 2 * latent_dim + 2
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.episode_steps = episode_steps

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.np_random.normal(size=self.observation_space.shape).astype(np.float32), {}

    def step(self, action):
        self.t += 1
        obs = self.np_random.normal(size=self.observation_space.shape).astype(np.float32)
        return obs, 0.0, False, self.t >= self.episode_steps, {}


def _config(args: argparse.Namespace, steps: int):
    from algorithms.gaifo.config import GaifoConfig

    return GaifoConfig(total_steps=steps, n_envs=args.n_envs, n_steps=args.n_steps,
                       checkpoint_every_steps=10 * steps)


def run_ppo(cfg, env_fns, seed: int) -> tuple[float, float]:
    """Plain SB3 PPO (wall, CPU-time) steps/s with GAIfO's PPO settings on ``env_fns`` (the env's own reward)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    # Monitor as GAIfO has it, so the env stack differs only by what GAIfO adds
    venv = DummyVecEnv([lambda fn=fn: Monitor(fn()) for fn in env_fns])
    model = PPO("MlpPolicy", venv, n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
                learning_rate=cfg.learning_rate, gamma=cfg.gamma, gae_lambda=cfg.gae_lambda,
                ent_coef=cfg.ent_coef, policy_kwargs={"net_arch": list(cfg.net_arch)}, seed=seed, device="cpu")
    model.set_logger(Logger(None, []))  # SB3's default logger would leave an empty SB3-<time> folder in /tmp
    start, cpu = time.perf_counter(), time.process_time()
    model.learn(cfg.total_steps)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    venv.close()
    return model.num_timesteps / elapsed, model.num_timesteps / cpu


def run_gaifo(cfg, env_fns, expert, latent_dim: int, time_limit: int, seed: int) -> tuple[float, float]:
    """GAIfO (train_gaifo_on_envs: PPO + discriminator rounds + relabelling + logging) (wall, CPU) steps/s.

    time_limit: each env's episode limit T [steps] (the fixed-length absorbing states need it)."""
    from algorithms.gaifo.train import train_gaifo_on_envs

    with tempfile.TemporaryDirectory() as out:
        start, cpu = time.perf_counter(), time.process_time()
        model, _ = train_gaifo_on_envs(cfg, env_fns, expert, latent_dim, out, seed, progress=False,
                                       time_limits=[time_limit] * len(env_fns))
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    return model.num_timesteps / elapsed, model.num_timesteps / cpu


def _dummy_setup(args: argparse.Namespace):
    """(env_fns, expert, latent_dim, time_limit) for the dummy env: random latents, a random 'demonstration'."""
    from algorithms.gaifo.train import expert_transitions

    cfg = _config(args, args.steps)
    demo = np.random.default_rng(0).normal(size=(201, args.latent_dim)).astype(np.float32)
    expert = expert_transitions([demo], cfg.disc_frames, cfg.disc_frame_stride)
    env_fns = [lambda: DummyLatentEnv(args.latent_dim, DUMMY_EPISODE_STEPS)] * cfg.n_envs
    return env_fns, expert, args.latent_dim, DUMMY_EPISODE_STEPS


def _same_env_setup(args: argparse.Namespace):
    """(env_fns, expert, latent_dim, time_limit) as train_gaifo builds them: the world's policy env and
    the lossless policy-px demonstration encoded by the same frozen encoder."""
    import envs  # noqa: F401
    from algorithms.common.policy import make_policy_env
    from algorithms.common.rae import load_or_train_rae
    from algorithms.gaifo.train import expert_transitions
    from envs.demos import cached_demo, load_demo
    from envs.registry import get_world

    cfg = _config(args, args.same_env_steps)
    rig = get_world(args.world).imitator_rig
    encoder = load_or_train_rae([args.world], rig, timing_rae_config(args.profile), seed=0, progress=False)
    demo = load_demo(cached_demo(args.world, rig, resolution=encoder.resolution_px, lossless=True),
                     resolution=encoder.resolution_px)
    expert = expert_transitions([encoder.encode(demo.frames)], cfg.disc_frames, cfg.disc_frame_stride)
    make = functools.partial(make_policy_env, args.world, rig, encoder,
                             max_episode_steps=cfg.max_episode_steps)
    return [make] * cfg.n_envs, expert, encoder.latent_dim, cfg.max_episode_steps or get_world(args.world).max_episode_steps


def _measure(args: argparse.Namespace, steps: int, setup) -> tuple[float, float, float, float]:
    """Median (PPO, GAIfO) wall steps/s, then the same by CPU time, over ``args.repeats`` interleaved runs."""
    cfg = _config(args, steps)
    env_fns, expert, latent_dim, time_limit = setup(args)
    ppo, gaifo = [], []
    for r in range(args.repeats):
        ppo.append(run_ppo(cfg, env_fns, seed=r))
        gaifo.append(run_gaifo(cfg, env_fns, expert, latent_dim, time_limit, seed=r))
    ppo, gaifo = np.asarray(ppo), np.asarray(gaifo)
    return (float(np.median(ppo[:, 0])), float(np.median(gaifo[:, 0])), float(np.median(ppo[:, 1])),
            float(np.median(gaifo[:, 1])))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed gaifo", description=__doc__.split("\n")[0])
    parser.add_argument("--env", choices=("both", "same", "dummy"), default="both", help="which comparisons")
    parser.add_argument("--world", default="voila/Road-01-v0", help="the same-env comparison's world")
    parser.add_argument("--latent-dim", type=int, default=50, help="dummy env's latent size (50: cpu profile)")
    parser.add_argument("--steps", type=int, default=8192, help="env steps per dummy-env run")
    parser.add_argument("--same-env-steps", type=int, default=2048, help="env steps per same-env run")
    parser.add_argument("--n-envs", type=int, default=4)
    parser.add_argument("--n-steps", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1 keeps timings stable)")
    parser.add_argument("--profile", default=None,
                        help="the same-env run uses this profile's RAE (e.g. paper) and one GAIfO cell of it is "
                             "estimated; default: the CPU RAE preset")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = parser.parse_args(argv)
    if args.profile and args.env == "dummy":
        parser.error("--profile sets the same-env run's encoder; use it with --env same or both")
    profile_steps = None
    if args.profile:
        from benchmarks.experiment.profiles import resolve_config

        profile_steps = resolve_config(args.profile).gaifo.total_steps
    for name, steps in (("--steps", args.steps), ("--same-env-steps", args.same_env_steps)):
        if steps < args.n_envs * args.n_steps:
            parser.error(f"{name}={steps} is less than one rollout ({args.n_envs} x {args.n_steps}); raise it "
                         "or lower --n-steps")
    torch.set_num_threads(args.threads)

    results: dict[str, tuple[float, float, float, float]] = {}
    if args.env in ("both", "same"):
        results["same_env"] = _measure(args, args.same_env_steps, _same_env_setup)
    if args.env in ("both", "dummy"):
        results["dummy_env"] = _measure(args, args.steps, _dummy_setup)
    ratios = {name: r[0] / r[1] for name, r in results.items()}
    cpu_ratios = {name: r[2] / r[3] for name, r in results.items()}
    # one cell of the profile: its PPO steps at GAIfO's same-env CPU rate (training only, one core)
    profile_cell_h = profile_steps / results["same_env"][3] / 3600 if profile_steps else None
    if args.json:
        out = {"world": args.world, "n_envs": args.n_envs, "n_steps": args.n_steps, "repeats": args.repeats,
               "steps_per_s": {f"{learner}_{name}": r[i] for name, r in results.items()
                               for i, learner in enumerate(("ppo", "gaifo"))},
               "cpu_steps_per_s": {f"{learner}_{name}": r[2 + i] for name, r in results.items()
                                   for i, learner in enumerate(("ppo", "gaifo"))},
               **{f"ratio_vs_{name}": ratio for name, ratio in ratios.items()},
               **{f"ratio_vs_{name}_cpu": ratio for name, ratio in cpu_ratios.items()},
               "target_ratio": TARGET_RATIO, "profile": args.profile, "profile_gaifo_steps": profile_steps,
               "profile_gaifo_cell_train_h": profile_cell_h, "loadavg_1min": os.getloadavg()[0]}
        print(json.dumps(out))
        return 0
    what = {"same_env": f"{args.world}, same camera + encoder, {args.same_env_steps} steps",
            "dummy_env": f"dummy env, {2 * args.latent_dim + 2}-d obs, {args.steps} steps"}
    print(f"| env | n_envs x n_steps | SB3 PPO steps/s | GAIfO steps/s (median of {args.repeats}) | PPO / GAIfO |")
    print("| --- | --- | --- | --- | --- |")
    for name, (ppo, gaifo, _, _) in results.items():
        print(f"| {what[name]} | {args.n_envs} x {args.n_steps} | {ppo:.0f} | {gaifo:.0f} | {ratios[name]:.2f}x |")
    for name, ratio in ratios.items():
        verdict = "meets" if ratio <= TARGET_RATIO else "MISSES"
        print(f"ratio plain PPO ({name.replace('_', ' ')}) / GAIfO steps/s: {ratio:.2f}x ({verdict} target "
              f"<= {TARGET_RATIO:.2f}x; by CPU time {cpu_ratios[name]:.2f}x)")
    if profile_cell_h is not None:
        print(f"one GAIfO cell of profile {args.profile!r}: {profile_steps} PPO steps at "
              f"{results['same_env'][3]:.1f} steps/s (CPU) = {profile_cell_h:.1f} h of training on one core "
              "(evaluation not included)")
    return 0
