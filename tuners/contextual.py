"""``python -m tuners.contextual``: the entry point of :mod:`tuners.experiments.contextual`."""

from tuners.experiments.contextual import main

if __name__ == "__main__":
    raise SystemExit(main())
