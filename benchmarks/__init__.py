"""The harness: suites, profiles, executors, the results store, statistics, figures and the CLIs."""

import core  # noqa: F401  (first: caps torch's CPU kernels before any torch operation, core/numerics.py)
