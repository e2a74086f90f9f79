"""``python -m tuners.compare``: the entry point of :mod:`tuners.experiments.compare`."""

from tuners.experiments.compare import main

if __name__ == "__main__":
    raise SystemExit(main())
