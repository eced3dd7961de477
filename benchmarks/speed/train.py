"""VOILA training throughput against two baselines measured in the same process.

    python -m benchmarks.speed train [--steps 150] [--threads 1] [--learning-starts 50] [--world voila/Road-01-v0]
                                     [--rig RIG] [--profile NAME] [--json]

``--rig`` defaults to the world's imitator rig (``car`` on roads, ``robot`` in the hallway).
``--profile`` (e.g. ``paper``) takes the profile's RAE architecture, resolution and latent, its reward
detector and resolution and its SAC settings (only the RAE's training is cut to 50 steps: its weights do
not change what a step costs), and prints last what one VOILA cell of that profile would take on one core:
the profile's SAC steps times the measured learning-phase step. Without it: VoilaConfig's defaults and the
CPU RAE preset.

Baselines, both with the VOILA trainer's SAC settings (VoilaConfig defaults: 3 x 256 nets, batch 256):

- **same env** (the fair one): plain SB3 SAC on the *same* world, camera and frozen encoder
  (``make_policy_env``) with a zero reward, so simulation, rendering of the policy camera and encoding
  are in both; what is left in the ratio is VOILA's reward (its own camera, keypoints, retrieval) and the
  trainer's plumbing (callbacks, logging, checkpoints). Both are timed over the whole run (the same
  ``learning_starts`` random warm-up plus ``--steps`` learning steps). Target: <= 1.25x.
- **dummy env**: plain SAC on random observations of the same size (SAC's own cost, nothing else).

Prints the per-step cost breakdown in CPU ms of this process (equal to wall ms on an idle core; on a
shared machine it leaves out the waiting for a core): sim + render, reward, encode, SAC gradient step,
episode resets (the env's reset and the reward's search over the whole demonstration, spread over the
run's steps), the scene build (an env's first reset loads its pybullet scene: once per run, spread over its
steps; plain SAC's run pays it too) and the rest (SAC acting and storing, wrappers, logging, building the
env and the reward, the final save), for budget sizing;
then, last, the ratios. ``--json`` prints one JSON object instead (keys ``steps_per_s``, ``ratio_vs_same_env``, ``ratio_vs_dummy_env``, ``per_step_ms``,
``loadavg_1min``, ``sac_gradient`` (the gradient step's FLOP counted from the network shapes, the rate it
achieves and that of the same products as plain ``torch.mm`` on this core: :mod:`benchmarks.speed.sac_flops`),
and ``cpu_steps_per_s`` / ``ratio_vs_same_env_cpu`` from this process's CPU time, which
a machine shared with other jobs disturbs far less than wall time), so a script can check the figure.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import time

import gymnasium
import numpy as np

from benchmarks.speed import timing_rae_config
from benchmarks.speed.sac_flops import gradient_limit


class DummyLatentEnv(gymnasium.Env):
    """Random float32 [obs_dim] observations, 100-step episodes: SAC's own cost with nothing else."""

    def __init__(self, obs_dim: int):
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = gymnasium.spaces.Box(-1, 1, (2,), np.float32)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return self.np_random.standard_normal(self.observation_space.shape).astype(np.float32), {}

    def step(self, action):
        self._t += 1
        obs = self.np_random.standard_normal(self.observation_space.shape).astype(np.float32)
        return obs, float(-abs(action[0])), False, self._t >= 100, {}


class _StepClock:
    """SB3 callback timing env steps after learning starts (wall time / steps)."""

    def __new__(cls, learning_starts: int):
        from stable_baselines3.common.callbacks import BaseCallback

        class Clock(BaseCallback):
            def __init__(self):
                super().__init__()
                self.t0 = None
                self.c0 = 0.0
                self.n0 = 0

            def _on_step(self) -> bool:
                if self.t0 is None and self.num_timesteps >= learning_starts:
                    self.t0, self.c0, self.n0 = time.perf_counter(), time.process_time(), self.num_timesteps
                return True

            def steps_per_s(self) -> float:
                return (self.num_timesteps - self.n0) / (time.perf_counter() - self.t0)

            def cpu_steps_per_s(self) -> float:
                return (self.num_timesteps - self.n0) / (time.process_time() - self.c0)

        return Clock()


class ZeroReward:
    """A RewardFunction that pays nothing and never ends an episode: the same-env baseline's reward."""

    def reset(self, frame: np.ndarray) -> None:
        pass

    def step(self, frame_t, action, frame_t1, done):
        from algorithms.common.reward_api import RewardOutput

        return RewardOutput(reward=0.0)


def _stage(name: str, t_start: float, quiet: bool = False) -> None:
    if not quiet:
        print(f"  [{time.perf_counter() - t_start:6.1f} s] {name}", flush=True)


def _mean_ms(fn, items) -> float:
    """Mean CPU ms of this process per call (the breakdown is CPU time: see the module docstring)."""
    t0 = time.process_time()
    for item in items:
        fn(item)
    return 1000 * (time.process_time() - t0) / max(1, len(items))


def main(argv: list[str]) -> int:
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import Logger

    import envs  # noqa: F401
    from algorithms.common.rae import load_or_train_rae
    from algorithms.voila.config import VoilaConfig
    from algorithms.voila.reward import VoilaReward
    from algorithms.voila.train import train_voila
    from envs.demos import cached_demo

    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed train")
    parser.add_argument("--world", default="voila/Road-01-v0")
    parser.add_argument("--steps", type=int, default=150, help="env steps per timed run (after learning starts)")
    parser.add_argument("--learning-starts", type=int, default=50)
    parser.add_argument("--rig", default=None, help="the imitator's rig (default: the world's, from the registry)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (0: leave torch's default)")
    parser.add_argument("--profile", default=None,
                        help="take the RAE, reward and SAC settings from this profile (e.g. paper) and estimate "
                             "one VOILA cell of it; default: VoilaConfig defaults, CPU RAE preset")
    parser.add_argument("--render-px", type=int, default=None,
                        help="one camera render per step at this size (rae.render_px; e.g. the reward's 128): "
                             "the policy's frames, the encoder's and the baselines' are its area resamples")
    parser.add_argument("--json", action="store_true", help="print one JSON object (steps/s, ratios) instead")
    args = parser.parse_args(argv)
    quiet = args.json
    if args.threads:
        torch.set_num_threads(args.threads)
    from envs import registry

    rig = args.rig or registry.get_world(args.world).imitator_rig

    timed_steps = args.learning_starts + args.steps
    run_length = dict(total_steps=timed_steps, learning_starts=args.learning_starts,
                      checkpoint_every_steps=10 * timed_steps)
    rae_config = timing_rae_config(args.profile)
    if args.render_px is not None:
        rae_config = dataclasses.replace(rae_config, render_px=args.render_px)
    if args.profile:
        from benchmarks.experiment.profiles import resolve_config

        profile_voila = resolve_config(args.profile).voila
        profile_steps = profile_voila.total_steps
        config = dataclasses.replace(profile_voila, **run_length)
    else:
        profile_steps = None
        config = VoilaConfig(**run_length)
    if not quiet:
        print(f"setup: RAE {rae_config.arch} {rae_config.resolution_px}px latent {rae_config.latent_dim}, "
              f"reward {config.reward.detector} {config.reward.resolution_px}px, SAC {config.net_arch} "
              f"batch {config.batch_size}")
    t_start = time.perf_counter()
    encoder = load_or_train_rae([args.world], rig, rae_config, seed=0, progress=False)
    demo = cached_demo(args.world, rig, resolution=config.reward.resolution_px)
    obs_dim = 2 * encoder.latent_dim + 2
    _stage("encoder and demonstration ready", t_start, quiet)

    # -- component costs ------------------------------------------------------------------------
    env = gymnasium.make(args.world, rig=rig, resolution=encoder.resolution_px,
                         reward_resolution=config.reward.resolution_px, render_resolution=encoder.render_px)
    rng = np.random.default_rng(0)
    c0 = time.process_time()
    obs, info = env.reset(seed=0)  # an env's first reset also builds its pybullet scene (once per run)
    first_reset_ms = 1000 * (time.process_time() - c0)
    frames, reward_frames = [obs], [info.get("reward_frame", obs)]
    t0 = time.process_time()
    n_env = 100
    for _ in range(n_env):
        obs, _, terminated, truncated, info = env.step(rng.uniform(-0.2, 0.2, 2).astype(np.float32))
        if terminated or truncated:
            obs, info = env.reset()
        frames.append(obs)
        reward_frames.append(info.get("reward_frame", obs))
    env_ms = 1000 * (time.process_time() - t0) / n_env
    reward = VoilaReward.from_demo_file(demo, config.reward)
    reward.reset(reward_frames[0])
    action = np.zeros(2, np.float32)
    pairs = list(zip(reward_frames[:-1], reward_frames[1:], strict=True))
    reward_ms = _mean_ms(lambda p: reward.step(p[0], action, p[1], False), pairs)
    encode_ms = _mean_ms(encoder.encode_one, frames)
    # an episode start: the env's reset (both cameras) and the reward's search over the whole demonstration
    env_reset_ms = _mean_ms(lambda seed: env.reset(seed=seed), range(5))
    reward_reset_ms = _mean_ms(reward.reset, reward_frames[:5])
    env.close()
    _stage("component costs measured", t_start, quiet)

    # -- plain SAC on a dummy env with the same input size ----------------------------------------
    sac_kwargs = dict(learning_rate=config.learning_rate, buffer_size=config.buffer_size,
                      learning_starts=config.learning_starts, batch_size=config.batch_size, gamma=config.gamma,
                      policy_kwargs={"net_arch": list(config.net_arch)}, seed=0, device="auto")
    dummy = SAC("MlpPolicy", DummyLatentEnv(obs_dim), **sac_kwargs)
    dummy.set_logger(Logger(None, []))  # SB3's default logger would leave an empty SB3-<time> folder in /tmp
    clock = _StepClock(config.learning_starts)
    dummy.learn(config.total_steps, callback=clock)
    sac_sps, sac_cpu_sps = clock.steps_per_s(), clock.cpu_steps_per_s()
    t0 = time.process_time()
    dummy.train(gradient_steps=20, batch_size=config.batch_size)
    grad_ms = 1000 * (time.process_time() - t0) / 20
    # the gradient's FLOP from the network shapes, and the same products as plain torch.mm on this core
    limit = gradient_limit(obs_dim, 2, config.net_arch, config.batch_size, grad_ms)
    _stage("plain SAC run done", t_start, quiet)

    # -- plain SAC on the same env (world, camera, encoder), zero reward ----------------------------
    from algorithms.common.policy import make_policy_env

    same_env = make_policy_env(args.world, rig, encoder=encoder, reward_fn=ZeroReward(),
                               max_episode_steps=config.max_episode_steps, action_slot=config.policy_action)
    same = SAC("MlpPolicy", same_env, **sac_kwargs)
    same.set_logger(Logger(None, []))
    t0, c0 = time.perf_counter(), time.process_time()
    same.learn(config.total_steps)
    same_env_total_s, same_env_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    same_env.close()
    _stage("plain SAC on the same env done", t_start, quiet)

    # -- the real VOILA trainer -------------------------------------------------------------------
    with tempfile.TemporaryDirectory() as out:
        t0, c0 = time.perf_counter(), time.process_time()
        trained = train_voila(config, [args.world], [demo], encoder, out, seed=0, progress=False, rig=rig)
        total_s, total_cpu_s = time.perf_counter() - t0, time.process_time() - c0
        with open(os.path.join(out, "logs", "episodes.csv")) as f:
            n_episodes = max(0, sum(1 for _ in f) - 1)  # rows after the header: episodes that ended
    _stage("VOILA trainer run done", t_start, quiet)
    # the trainer's own steps/s includes the random-action warm-up; estimate the learning phase from the
    # warm-up cost (no gradient steps) measured by the component timings
    warm_s = args.learning_starts * (env_ms + reward_ms + encode_ms) / 1000
    voila_sps = args.steps / max(1e-9, total_s - warm_s)
    step_ms = 1000 * (total_cpu_s - args.learning_starts * (env_ms + reward_ms + encode_ms) / 1000) / args.steps
    # episode starts, spread over the run's steps (random-action episodes are short: resets are frequent)
    reset_ms = (n_episodes + 1) / config.total_steps * (env_reset_ms + reward_reset_ms)
    # the trainer's env builds its scene at its first reset, as every fresh env does (plain SAC's too)
    build_ms = max(0.0, first_reset_ms - env_reset_ms) / config.total_steps
    rest_ms = step_ms - (env_ms + reward_ms + encode_ms + grad_ms + reset_ms + build_ms)

    same_env_sps = config.total_steps / same_env_total_s
    voila_whole_sps = config.total_steps / total_s
    ratio_same = same_env_sps / voila_whole_sps
    ratio_dummy = sac_sps / voila_sps
    # CPU time of this process (one torch thread, no subprocesses): on a machine shared with other jobs
    # it counts the work done, not the waiting for a core, so the ratio does not drift with the load
    ratio_same_cpu = (config.total_steps / same_env_cpu_s) / (config.total_steps / total_cpu_s)
    # one cell of the profile: its SAC steps at this run's learning-phase step (training only, one core)
    profile_cell_h = profile_steps * step_ms / 3.6e6 if profile_steps else None
    if args.json:
        print(json.dumps({
            "world": args.world, "steps": config.total_steps, "learning_starts": config.learning_starts,
            "torch_threads": torch.get_num_threads(),
            "steps_per_s": {"voila_trainer": voila_whole_sps, "voila_trainer_learning_phase": voila_sps,
                            "sac_same_env_zero_reward": same_env_sps, "sac_dummy_env": sac_sps},
            "cpu_steps_per_s": {"voila_trainer": config.total_steps / total_cpu_s,
                                "sac_same_env_zero_reward": config.total_steps / same_env_cpu_s,
                                "sac_dummy_env": sac_cpu_sps},
            "ratio_vs_same_env": ratio_same, "ratio_vs_same_env_cpu": ratio_same_cpu,
            "ratio_vs_dummy_env": ratio_dummy, "target_ratio_vs_same_env": 1.25,
            "per_step_ms": {"sim_render": env_ms, "reward": reward_ms, "encode": encode_ms,
                            "sac_gradient": grad_ms, "episode_resets": reset_ms, "scene_build": build_ms,
                            "rest": rest_ms},
            "per_reset_ms": {"env": env_reset_ms, "reward_full_search": reward_reset_ms},
            "scene_build_ms": first_reset_ms - env_reset_ms,
            "sac_gradient": limit,
            "voila_episodes": n_episodes + 1,
            "rae": {"arch": rae_config.arch, "resolution_px": rae_config.resolution_px,
                    "latent_dim": rae_config.latent_dim, "render_px": rae_config.render_px},
            "reward": {"detector": config.reward.detector, "resolution_px": config.reward.resolution_px},
            "profile": args.profile, "profile_voila_steps": profile_steps,
            "profile_voila_cell_train_h": profile_cell_h,
            "loadavg_1min": os.getloadavg()[0],
        }))
        return 0

    rows = [
        ("sim + render (policy + reward camera)", env_ms),
        (f"reward ({config.reward.detector}, {config.reward.resolution_px}px)", reward_ms),
        (f"encode ({rae_config.arch} {rae_config.resolution_px}px)", encode_ms),
        ("SAC gradient step", grad_ms),
        (f"episode resets ({n_episodes + 1} in {config.total_steps} steps)", reset_ms),
        ("scene build (first reset, once per run)", build_ms),
        ("rest (wrappers, logging, SAC act/store)", rest_ms),
        ("VOILA trainer step, total (learning phase)", step_ms),
        ("plain SAC step on dummy env", 1000 / sac_cpu_sps),
    ]
    print(f"\n{'per env step':<44}{'ms':>8}")
    for name, ms in rows:
        print(f"{name:<44}{ms:>8.1f}")
    print(f"\n{'throughput':<44}{'steps/s':>8}")
    print(f"{'plain SAC, dummy env, ' + str(obs_dim) + '-d input':<44}{sac_sps:>8.1f}")
    print(f"{'plain SAC, same env, zero reward (whole run)':<44}{same_env_sps:>8.1f}")
    print(f"{'VOILA trainer (whole run)':<44}{voila_whole_sps:>8.1f}")
    print(f"{'VOILA trainer (learning phase, ' + args.world + ')':<44}{voila_sps:>8.1f}")
    overhead = (step_ms - 1000 / sac_cpu_sps - env_ms - reward_ms - encode_ms) / (1000 / sac_cpu_sps)
    print(f"SAC gradient step: {limit['flop_per_step'] / 1e6:.0f} MFLOP (batch {config.batch_size}, "
          f"{list(config.net_arch)}) at {limit['achieved_flop_per_s'] / 1e9:.1f} GFLOP/s; the same products as "
          f"plain torch.mm: {limit['matmul_flop_per_s_same_shapes'] / 1e9:.1f} GFLOP/s "
          f"({100 * limit['fraction_of_matmul_rate']:.0f}% of it)")
    print(f"harness overhead beyond env+reward+encode: {100 * overhead:.0f}% of a plain SAC step")
    print(f"meta steps_per_s (whole run incl. warm-up): {trained.meta['steps_per_s']:.1f}")
    print(f"ratio plain SAC (dummy env) / VOILA trainer steps/s: {ratio_dummy:.2f}x")
    print(f"ratio plain SAC (same env) / VOILA trainer steps/s: {ratio_same:.2f}x (target <= 1.25x; "
          f"by CPU time {ratio_same_cpu:.2f}x)")
    if profile_cell_h is not None:
        print(f"one VOILA cell of profile {args.profile!r}: {profile_steps} SAC steps x {step_ms:.0f} ms = "
              f"{profile_cell_h:.1f} h of training on one core (evaluation not included)")
    return 0
