"""Speed benchmarks: each prints a table and, on its last line, the ratio to a baseline run in the same process.

    python -m benchmarks.speed envs     # env step vs bare pybullet render
    python -m benchmarks.speed render   # road render: shadows, draw calls, texture sizes, tiles
    python -m benchmarks.speed reward   # VOILA reward vs bare keypoint detection
    python -m benchmarks.speed reset-search  # the reward's first-frame demo search vs its per-frame reference
    python -m benchmarks.speed train    # VOILA training throughput vs plain SB3 SAC
    python -m benchmarks.speed gaifo    # GAIfO throughput vs plain SB3 PPO
    python -m benchmarks.speed harness  # suite wall time vs its cells' own time; --workers 2 vs 1
    python -m benchmarks.speed resample # one render per step: what the policy RAE would see
    python -m benchmarks.speed evaluation  # a policy env per world vs a fresh env per episode

Each name is a module ``benchmarks.speed.<name>`` (dashes as underscores) with ``main(argv: list[str]) -> int``.
"""

BENCHMARKS = ("envs", "render", "reward", "reset-search", "train", "gaifo", "harness", "resample", "evaluation")

TIMING_RAE_TRAINING = {"n_frames": 256, "train_steps": 50, "batch_size": 32}
"""The timing runs train their RAE only as far as it must be to exist: its weights do not change a step's cost."""


def timing_rae_config(profile: str | None = None):
    """The RAE the ``train`` and ``gaifo`` timings encode with: ``profile``'s architecture, resolution and
    latent (the CPU preset without one), trained as :data:`TIMING_RAE_TRAINING` says."""
    import dataclasses

    from algorithms.common.rae import RAEConfig

    if profile is None:
        return RAEConfig.cpu(**TIMING_RAE_TRAINING)
    from benchmarks.experiment.profiles import resolve_config

    return dataclasses.replace(resolve_config(profile).rae, **TIMING_RAE_TRAINING)
