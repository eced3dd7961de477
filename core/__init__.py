"""The bottom layer: configuration, errors, the content-keyed cache, atomic writes and the trajectory metric.

``envs``, ``algorithms`` and ``benchmarks`` all import it; it imports none of them (checked by
``tests/test_layers.py``), so the worlds never depend on the learners or the harness.
"""

from core.numerics import pin_cpu_kernels as _pin_cpu_kernels

_pin_cpu_kernels()  # before torch's first operation in any process that imports this project (core/numerics.py)
