"""``python -m benchmarks.run``: run a suite's grid of cells, then its report steps (summary, tables,
figures). The driver is :mod:`benchmarks.runner.driver`; this module is its command line."""

from benchmarks.runner.driver import main

if __name__ == "__main__":
    raise SystemExit(main())
