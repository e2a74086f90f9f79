"""``python -m tuners.study``: the entry point of :mod:`tuners.experiments.study`."""

from tuners.experiments.study import main

if __name__ == "__main__":
    raise SystemExit(main())
