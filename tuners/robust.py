"""``python -m tuners.robust``: the entry point of :mod:`tuners.experiments.robust`."""

from tuners.experiments.robust import main

if __name__ == "__main__":
    raise SystemExit(main())
