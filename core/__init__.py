"""The bottom layer: configuration, errors, the content-keyed cache, atomic writes and the trajectory metric.

``envs``, ``algorithms`` and ``benchmarks`` all import it; it imports none of them (checked by
``tests/test_layers.py``), so the worlds never depend on the learners or the harness.
"""

from core.numerics import pin_cpu_kernels as _pin_cpu_kernels
from core.numerics import pin_numpy_dispatch as _pin_numpy_dispatch

_pin_cpu_kernels()  # before torch's first operation in any process that imports this project (core/numerics.py)
_pin_numpy_dispatch()  # before numpy's import, where the project is imported first (core/numerics.py)
