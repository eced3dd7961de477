"""``python -m benchmarks.speed resample``: does the policy's RAE see the same thing when its frame is an
area-resample of the reward camera's render instead of a render at its own resolution?

One render per step (the env's ``render_resolution``) would draw the camera once at the larger resolution
(the reward's, 128 px) and shrink it with ``cv2.INTER_AREA`` for the policy (64 px). The RAE, though, was
trained on frames rendered at 64 px directly. At the poses of an expert rollout on each world (same pose, same time, same
pybullet client) this compares the two kinds of policy frame:

- mean abs pixel difference (0..255), beside the difference between two consecutive native frames (one
  control step of motion: the size of the signal the policy reads);
- RAE latent difference per dim divided by that dim's std over the native frames, beside the same
  for one step of motion, and its systematic part (the per-dim mean shift);
- RAE reconstruction MSE (pixels in [0, 1]) of either kind;
- the env step's cost [ms] with each frame pipeline (:data:`PIPELINES`), measured in the same process.

    python -m benchmarks.speed resample [--poses 200] [--json]

The RAE is the quick profile's (small_conv 64 px, latent 50, 1500 frames, 1000 steps), one per domain
(loaded from the cache or trained: minutes on one core).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

DEFAULT_WORLDS = ("voila/Road-01-v0", "voila/Road-02-v0", "voila/Hallway-v0")


def expert_frame_pairs(world_id: str, policy_px: int, render_px: int, n_poses: int, seed: int = 0
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(native, resampled): uint8 [N, P, P, 3] each (N = ``n_poses``), at the poses of seeded expert
    rollouts (seeds ``seed``, ``seed + 1``, ... until there are enough).

    native: rendered at ``policy_px``; resampled: rendered at ``render_px`` and INTER_AREA-shrunk.
    """
    import gymnasium

    import envs  # noqa: F401
    from envs.base import area_resample
    from envs.rollout import rollout

    env = gymnasium.make(world_id, resolution=policy_px)
    base = env.unwrapped
    native, resampled = [], []

    def act(obs, info):
        # the frame the env rendered at policy_px, and the same view (pose, time, motion) at render_px
        big = base.render_pose(info["pose"], render_px)
        native.append(np.asarray(obs))
        resampled.append(area_resample(big, policy_px))
        return base.expert_action(0.0)

    try:
        while len(native) < n_poses:
            rollout(env, act, seed, max_steps=n_poses - len(native))
            seed += 1
    finally:
        env.close()
    return np.stack(native), np.stack(resampled)


def _rae(world_ids: list[str], rig: str, directory: str | None = None):
    """(encoder, decoder) modules of the quick-profile RAE for these worlds (cached or trained), or of the
    RAE saved in ``directory`` (a cache folder with ``config.json`` and ``model.pt``)."""
    import torch

    from algorithms.common import rae_nets
    from algorithms.common.rae import RAEConfig, load_or_train_rae

    if directory is None:
        config = RAEConfig(arch="small_conv", resolution_px=64, latent_dim=50, n_frames=1500, train_steps=1000,
                           batch_size=64, device="cpu")
        directory = load_or_train_rae(world_ids, rig, config, seed=0, progress=False).path
    directory = Path(directory)
    config = RAEConfig.from_dict(json.loads((directory / "config.json").read_text()))
    encoder, decoder = rae_nets.build(config.arch, config.resolution_px, config.latent_dim)
    state = torch.load(directory / "model.pt", map_location="cpu", weights_only=True)
    encoder.load_state_dict(state["encoder"])
    decoder.load_state_dict(state["decoder"])
    return encoder.eval(), decoder.eval()


def compare(native: np.ndarray, resampled: np.ndarray, encoder, decoder) -> dict[str, float]:
    """The figures in the module docstring for one world's frame pairs uint8 [N, P, P, 3]."""
    import torch

    def to_x(frames):
        return torch.from_numpy(frames).permute(0, 3, 1, 2).float().div(255.0)

    with torch.inference_mode():
        xn, xr = to_x(native), to_x(resampled)
        zn, zr = encoder(xn), encoder(xr)
        rec_n = float(((decoder(zn) - xn) ** 2).mean())
        rec_r = float(((decoder(zr) - xr) ** 2).mean())
    zn, zr = zn.numpy(), zr.numpy()
    std = zn.std(0) + 1e-8
    # one step of motion: consecutive poses of one rollout (pairs across a rollout boundary are few)
    n16, r16 = native.astype(np.int16), resampled.astype(np.int16)
    return {
        "n_frames": len(native),
        "pixel_mad_resampled_vs_native": float(np.abs(r16 - n16).mean()),
        "pixel_mad_one_step_native": float(np.abs(n16[1:] - n16[:-1]).mean()),
        "latent_diff_over_std_resampled_vs_native": float((np.abs(zr - zn) / std).mean()),
        "latent_diff_over_std_one_step_native": float((np.abs(zn[1:] - zn[:-1]) / std).mean()),
        # the systematic part of the difference: per-dim mean shift, in stds
        "latent_bias_over_std_resampled_vs_native": float((np.abs((zr - zn).mean(0)) / std).mean()),
        "recon_mse_native": rec_n,
        "recon_mse_resampled": rec_r,
    }


PIPELINES = {
    # name: (what it is, extra gymnasium.make kwargs beyond resolution=policy_px)
    "policy_native": ("policy camera alone, rendered at its size (GAIfO, evaluation, RAE frames now)", {}),
    "policy_from_render_px": ("policy camera alone, rendered at render_px and resampled", {"render": True}),
    "two_renders": ("policy + reward camera, each rendered at its size (VOILA training now)", {"reward": True}),
    "one_render": ("policy + reward camera from one render at render_px", {"reward": True, "render": True}),
}


def step_ms(world_id: str, policy_px: int, render_px: int, n_steps: int = 40) -> dict[str, float]:
    """Mean env step [ms] (expert actions, seeded) for each of :data:`PIPELINES`, interleaved in one process."""
    import gymnasium

    import envs  # noqa: F401

    made = {}
    for name, (_, opts) in PIPELINES.items():
        kwargs = {"resolution": policy_px}
        if opts.get("reward"):
            kwargs["reward_resolution"] = render_px
        if opts.get("render"):
            kwargs["render_resolution"] = render_px
        made[name] = gymnasium.make(world_id, **kwargs)
    total = dict.fromkeys(made, 0.0)
    try:
        for rep in range(2):  # two interleaved rounds so a load spike hits every pipeline alike
            for name, env in made.items():
                env.reset(seed=rep)
                start = time.perf_counter()
                for _ in range(n_steps // 2):
                    _, _, terminated, truncated, _ = env.step(env.unwrapped.expert_action(0.0))
                    if terminated or truncated:
                        env.reset(seed=rep + 100)
                total[name] += time.perf_counter() - start
    finally:
        for env in made.values():
            env.close()
    return {name: 1000 * t / (2 * (n_steps // 2)) for name, t in total.items()}


def main(argv: list[str]) -> int:
    import torch

    from envs.registry import get_world

    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed resample", description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", nargs="+", default=list(DEFAULT_WORLDS))
    parser.add_argument("--poses", type=int, default=200, help="expert poses per world")
    parser.add_argument("--policy-px", type=int, default=64)
    parser.add_argument("--render-px", type=int, default=128)
    parser.add_argument("--rae", action="append", default=[], metavar="DOMAIN=DIR",
                        help="use the RAE saved in DIR for a domain (road, hallway) instead of the cached quick one")
    parser.add_argument("--no-timing", action="store_true", help="skip the env step timings")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    rae_dirs = dict(item.split("=", 1) for item in args.rae if "=" in item)
    if len(rae_dirs) != len(args.rae):
        parser.error("--rae takes DOMAIN=DIR, e.g. --rae road=~/.cache/voila-bench/rae/KEY")
    by_domain: dict[tuple[str, str], list[str]] = {}
    for world in args.worlds:
        info = get_world(world)
        by_domain.setdefault((info.domain, info.imitator_rig), []).append(world)
    rows = {}
    for (domain, rig), worlds in by_domain.items():
        encoder, decoder = _rae(worlds, rig, rae_dirs.get(domain))
        for world in worlds:
            native, resampled = expert_frame_pairs(world, args.policy_px, args.render_px, args.poses)
            rows[world] = compare(native, resampled, encoder, decoder)
            if not args.no_timing:
                rows[world] |= {f"step_ms_{k}": v for k, v in step_ms(world, args.policy_px, args.render_px).items()}
    if args.json:
        print(json.dumps({"policy_px": args.policy_px, "render_px": args.render_px, "worlds": rows}))
        return 0
    keys = list(next(iter(rows.values())))
    print("| figure | " + " | ".join(rows) + " |")
    print("|" + " --- |" * (len(rows) + 1))
    for key in keys:
        print(f"| {key} | " + " | ".join(f"{row[key]:.4g}" for row in rows.values()) + " |")
    if not args.no_timing:
        print("\nenv step pipelines: " + "; ".join(f"{k} = {what}" for k, (what, _) in PIPELINES.items()))
    return 0
