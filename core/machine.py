"""What CPU a result was made on: float kernels differ by instruction set, so weights trained from the same
seed and data (the shared RAE) are bit-equal on one CPU kind and not across kinds (measured: the road RAE
under one cache key had sha256 5369f8f0... on an AMD EPYC AVX2 machine, results/height-sweep/standard-v1/,
and 937f85b2... on a machine whose CPU was not recorded, results/mismatch/standard-v1/)."""

from __future__ import annotations

import platform
from pathlib import Path

ISA_FLAGS = ("avx", "avx2", "fma", "avx512f", "avx512_bf16", "avx512_vnni", "amx_tile")
"""The /proc/cpuinfo flags that pick which float kernels torch and numpy run."""


def cpu_description(cpuinfo: Path = Path("/proc/cpuinfo")) -> dict[str, object]:
    """``{"model": "AMD EPYC 7B13", "isa": ["avx", "avx2", ...], "machine": "x86_64"}``; model and isa are
    ``None`` where ``cpuinfo`` cannot be read (not Linux)."""
    model, flags = None, None
    try:
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and model is None:
                model = value.strip()
            elif key.strip() == "flags" and flags is None:
                flags = set(value.split())
    except OSError:
        pass
    return {"model": model, "isa": None if flags is None else [f for f in ISA_FLAGS if f in flags],
            "machine": platform.machine()}
