"""Cap torch's CPU kernels at AVX2, so that a machine with AVX-512 picks the code paths an AVX2 machine does.

Why: the shared RAE trained under one cache key came out with other weights on another CPU kind (road RAE
``5369f8f0...`` on AMD EPYC AVX2 machines, as in results/height-sweep/standard-v1/, ``937f85b2...`` on a
machine whose CPU was not recorded, as in results/mismatch/standard-v1/), and
that moves results as much as a seed does (results/REPORT.md, "The shared encoder is one draw"). Three
libraries pick their code path by CPU: ATen's vector kernels (``ATEN_CPU_CAPABILITY``), oneDNN's
convolutions (``ONEDNN_MAX_CPU_ISA``) and MKL's BLAS (``MKL_CBWR``, its conditional numerical
reproducibility); pytorch/pytorch#155552 and Deep-MI/FastSurfer#892 found the ATen cap alone not enough.

What is capped by default, and why only that (measured on an AMD EPYC AVX2 machine):
- ATen and oneDNN at AVX2: the RAE's weights and the whole ``mismatch`` smoke summary are byte-identical
  with and without them, so no result made on such a machine moves.
- MKL is **not** capped by default: ``MKL_CBWR=AVX2`` leaves the RAE and VOILA's cells identical but
  changes GAIfO's (by 2e-8 m in a smoke cell, which training amplifies), so committed GAIfO cells would no
  longer repeat. Set it yourself (``export MKL_CBWR=AVX2``, or ``COMPATIBLE`` across CPU vendors) to cap
  all three where results must agree across CPU kinds; cell and RAE ``meta.json`` record it (``kernels``).
Not measured: an AVX-512 machine (none was available), so whether the cap makes its RAE equal to this
machine's is open; the harness's ``[encoders]`` check stays the safety net.

The variables act only if set before torch's first operation in a process (the choice is made lazily, at
the first kernel call; importing torch is fine). Importing ``core`` sets them; ``algorithms`` and
``benchmarks`` import ``core`` first, and ``envs`` imports it through its registry (its own ``__init__`` is
left alone on purpose: the envs source hash is the worlds' code version every results folder checks), so
every entry point of this project is capped (``tests/test_numerics.py`` checks each package).
A value already in the environment is kept (``ATEN_CPU_CAPABILITY=avx512`` opts out). Only on x86-64:
the names mean nothing elsewhere.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import MutableMapping

PINNED_KERNELS = {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2"}
"""Environment variable -> the value this project sets unless the user set one."""
RECORDED_KERNELS = (*PINNED_KERNELS, "MKL_CBWR")
"""The variables a result's meta records (MKL's is the user's choice: see the module docstring)."""
X86_64 = ("x86_64", "amd64")


def pin_cpu_kernels(environ: MutableMapping[str, str] = os.environ, machine: str | None = None) -> dict[str, str]:
    """Set each of :data:`PINNED_KERNELS` in ``environ`` that is not set (x86-64 only); return the values now
    in ``environ`` for those names (empty off x86-64)."""
    if (machine or platform.machine()).lower() not in X86_64:
        return {}
    for name, value in PINNED_KERNELS.items():
        environ.setdefault(name, value)
    return {name: environ[name] for name in PINNED_KERNELS}


def kernel_settings() -> dict[str, object]:
    """What this process computes with: :data:`RECORDED_KERNELS` as they are now, and the ATen capability
    torch chose (``None`` when torch was not imported: asking would make the choice)."""
    torch = sys.modules.get("torch")
    capability = torch.backends.cpu.get_cpu_capability() if torch is not None else None
    return {**{name: os.environ.get(name) for name in RECORDED_KERNELS}, "aten_capability": capability}
