"""``python -m tuners.limits``: the entry point of :mod:`tuners.experiments.limits`."""

from tuners.experiments.limits import main

if __name__ == "__main__":
    raise SystemExit(main())
