"""Worked examples of extending the harness from outside it (``python -m benchmarks.run --entry ...``)."""
