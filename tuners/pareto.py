"""``python -m tuners.pareto``: the entry point of :mod:`tuners.experiments.pareto`."""

from tuners.experiments.pareto import main

if __name__ == "__main__":
    raise SystemExit(main())
