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

numpy picks its SIMD loops by CPU too (its dispatch targets ``X86_V3`` = AVX2 and ``X86_V4``, ``AVX512_ICL``,
``AVX512_SPR`` = AVX-512), and the AVX-512 loops round some sums otherwise: the trajectory metrics (nDTW) of a
committed summary came out 1e-16 apart on an AVX-512 machine. On a CPU with AVX-512 the project sets
``NPY_DISABLE_CPU_FEATURES`` to those AVX-512 targets (:data:`NUMPY_AVX512_TARGETS`) so numpy runs the AVX2
loops an AVX2 machine runs. numpy reads it once, at its import: it acts where the project is imported before
numpy (every entry point, ``python -m benchmarks.run`` and the cells it spawns, which inherit the variable);
:func:`kernel_settings` records whether numpy's AVX-512 loops were on in the process that made a result.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import MutableMapping
from pathlib import Path

PINNED_KERNELS = {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2"}
"""Environment variable -> the value this project sets unless the user set one."""
NUMPY_AVX512_TARGETS = "X86_V4 AVX512_ICL AVX512_SPR"
"""numpy's AVX-512 dispatch targets (numpy 2.x names); disabled where the CPU has them."""
RECORDED_KERNELS = (*PINNED_KERNELS, "MKL_CBWR", "NPY_DISABLE_CPU_FEATURES")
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


def cpu_has_avx512(cpuinfo: Path = Path("/proc/cpuinfo")) -> bool:
    """The CPU reports AVX-512 Foundation (Linux's cpuinfo flags; False where that cannot be read)."""
    try:
        return " avx512f" in cpuinfo.read_text()
    except OSError:
        return False


def pin_numpy_dispatch(environ: MutableMapping[str, str] = os.environ, has_avx512: bool | None = None) -> str | None:
    """On a CPU with AVX-512, disable numpy's AVX-512 dispatch targets unless the user set
    ``NPY_DISABLE_CPU_FEATURES``; returns the variable's value now (None: not set). Effective only if numpy is
    not imported yet."""
    if has_avx512 is None:
        has_avx512 = cpu_has_avx512()
    if has_avx512:
        environ.setdefault("NPY_DISABLE_CPU_FEATURES", NUMPY_AVX512_TARGETS)
    return environ.get("NPY_DISABLE_CPU_FEATURES")


def numpy_avx512_loops() -> bool | None:
    """Whether numpy in this process dispatches to its AVX-512 loops (None: numpy not imported, or no such
    target in this numpy)."""
    numpy = sys.modules.get("numpy")
    if numpy is None:
        return None
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:
        return None
    return bool(__cpu_features__.get("X86_V4")) if "X86_V4" in __cpu_features__ else None


def kernel_settings() -> dict[str, object]:
    """What this process computes with: :data:`RECORDED_KERNELS` as they are now, and the ATen capability
    torch chose (``None`` when torch was not imported: asking would make the choice)."""
    torch = sys.modules.get("torch")
    capability = torch.backends.cpu.get_cpu_capability() if torch is not None else None
    return {**{name: os.environ.get(name) for name in RECORDED_KERNELS}, "aten_capability": capability,
            "numpy_avx512": numpy_avx512_loops()}
