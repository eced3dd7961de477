"""Dispatch ``python -m benchmarks.speed NAME [args]`` to ``benchmarks.speed.NAME.main``."""

import importlib
import sys

from benchmarks.speed import BENCHMARKS


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in BENCHMARKS:
        print(f"usage: python -m benchmarks.speed {{{','.join(BENCHMARKS)}}} [options]", file=sys.stderr)
        return 2
    module = importlib.import_module(f"benchmarks.speed.{argv[0].replace('-', '_')}")
    return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
