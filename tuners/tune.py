"""``python -m tuners.tune``: the entry point of :mod:`tuners.experiments.tune`."""

from tuners.experiments.tune import main

if __name__ == "__main__":
    raise SystemExit(main())
