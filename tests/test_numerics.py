"""core.numerics: importing the project caps torch's CPU kernels at AVX2 before torch's first operation,
and keeps what the user set (why: core/numerics.py; the cross-CPU effect itself needs another CPU kind)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from core.numerics import PINNED_KERNELS, pin_cpu_kernels

ROOT = Path(__file__).resolve().parents[1]
PROBE = ("import json, os, torch, {package}; torch.ones(8).sum(); "
         "print(json.dumps({{'capability': torch.backends.cpu.get_cpu_capability(), "
         "'env': {{k: os.environ.get(k) for k in {names!r}}}}}))")


def _probe(package: str, **env: str) -> dict:
    """Import torch, then ``package``, then run a torch op in a fresh interpreter; its capability and the env."""
    clean = {k: v for k, v in os.environ.items() if k not in PINNED_KERNELS}
    code = PROBE.format(package=package, names=sorted(PINNED_KERNELS))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env={**clean, **env, "PYTHONPATH": str(ROOT)},
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_pin_sets_what_is_missing_and_keeps_what_the_user_set():
    environ = {"ATEN_CPU_CAPABILITY": "default"}
    assert pin_cpu_kernels(environ, machine="x86_64") == {**PINNED_KERNELS, "ATEN_CPU_CAPABILITY": "default"}
    assert environ["ONEDNN_MAX_CPU_ISA"] == "AVX2" and environ["ATEN_CPU_CAPABILITY"] == "default"
    assert "MKL_CBWR" not in environ  # MKL's mode is the user's (it changes GAIfO's sums: core/numerics.py)
    other = {}
    assert pin_cpu_kernels(other, machine="aarch64") == {} and other == {}  # the names mean nothing there


@pytest.mark.long  # one fresh interpreter per package
def test_each_package_caps_the_kernels_even_when_torch_was_imported_first():
    for package in ("core", "envs", "algorithms", "benchmarks"):
        result = _probe(package)
        assert result["env"] == PINNED_KERNELS, package
        # AVX2 where the CPU has it; never AVX-512 (which an AVX-512 machine would pick uncapped)
        assert result["capability"] in ("AVX2", "DEFAULT"), (package, result)


def test_kernel_settings_record_the_variables_and_the_capability():
    import torch  # noqa: F401  (imported by the tests already; the record asks it)

    from core.numerics import RECORDED_KERNELS, kernel_settings

    record = kernel_settings()
    assert set(record) == {*RECORDED_KERNELS, "aten_capability", "numpy_avx512"}
    assert record["numpy_avx512"] in (True, False, None)
    assert record["aten_capability"] == torch.backends.cpu.get_cpu_capability()
    assert record["ATEN_CPU_CAPABILITY"] == os.environ.get("ATEN_CPU_CAPABILITY")


def test_a_user_setting_wins():
    result = _probe("benchmarks", ATEN_CPU_CAPABILITY="default")
    assert result["capability"] == "DEFAULT" and result["env"]["ATEN_CPU_CAPABILITY"] == "default"


def test_numpy_dispatch_is_capped_only_on_avx512_cpus_and_the_users_choice_is_kept():
    from core.numerics import NUMPY_AVX512_TARGETS, pin_numpy_dispatch

    environ = {}
    assert pin_numpy_dispatch(environ, has_avx512=True) == NUMPY_AVX512_TARGETS
    assert environ == {"NPY_DISABLE_CPU_FEATURES": NUMPY_AVX512_TARGETS}
    avx2 = {}
    assert pin_numpy_dispatch(avx2, has_avx512=False) is None and avx2 == {}  # nothing changes there
    mine = {"NPY_DISABLE_CPU_FEATURES": ""}  # the user's opt-out: numpy's own choice
    assert pin_numpy_dispatch(mine, has_avx512=True) == "" and mine["NPY_DISABLE_CPU_FEATURES"] == ""


def test_cpu_flags_are_read_from_cpuinfo(tmp_path):
    from core.numerics import cpu_has_avx512

    (tmp_path / "avx512").write_text("flags\t\t: fpu sse2 avx2 avx512f avx512dq\n")
    (tmp_path / "avx2").write_text("flags\t\t: fpu sse2 avx2 fma\n")
    assert cpu_has_avx512(tmp_path / "avx512") and not cpu_has_avx512(tmp_path / "avx2")
    assert not cpu_has_avx512(tmp_path / "missing")


@pytest.mark.long  # a fresh interpreter
def test_importing_the_project_before_numpy_turns_numpys_avx512_loops_off():
    from core.numerics import cpu_has_avx512

    if not cpu_has_avx512():
        pytest.skip("this CPU has no AVX-512: numpy runs its AVX2 loops anyway")
    clean = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    code = ("import benchmarks, numpy; from core.numerics import kernel_settings; "
            "print(kernel_settings()['numpy_avx512'])")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env={**clean, "PYTHONPATH": str(ROOT)},
                         capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "False"
