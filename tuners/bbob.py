"""``python -m tuners.bbob``: the entry point of :mod:`tuners.experiments.bbob`."""

from tuners.experiments.bbob import main

if __name__ == "__main__":
    raise SystemExit(main())
