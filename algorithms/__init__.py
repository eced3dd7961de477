"""The learners: a shared core (``algorithms.common``), VOILA and GAIfO."""

import core  # noqa: F401  (first: caps torch's CPU kernels before any torch operation, core/numerics.py)
