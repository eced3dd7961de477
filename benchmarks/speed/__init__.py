"""Speed benchmarks: each prints a table and, on its last line, the ratio to a baseline run in the same process.

    python -m benchmarks.speed envs     # env step vs bare pybullet render (issues 2, 3)
    python -m benchmarks.speed render   # road render: shadows, draw calls, texture sizes, tiles (issue 16)
    python -m benchmarks.speed reward   # VOILA reward vs bare keypoint detection (issue 4)
    python -m benchmarks.speed train    # VOILA training throughput vs plain SB3 SAC (issue 4)
    python -m benchmarks.speed gaifo    # GAIfO throughput vs plain SB3 PPO (issue 5)
    python -m benchmarks.speed harness  # suite wall time vs its cells' own time; --workers 2 vs 1 (issue 6)
    python -m benchmarks.speed resample # one render per step: what the policy RAE would see (issue 16)

Each name is a module ``benchmarks.speed.<name>`` with ``main(argv: list[str]) -> int``.
"""

BENCHMARKS = ("envs", "render", "reward", "train", "gaifo", "harness", "resample")
