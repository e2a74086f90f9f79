"""``python -m tuners.refine``: the entry point of :mod:`tuners.experiments.refine`."""

from tuners.experiments.refine import main

if __name__ == "__main__":
    raise SystemExit(main())
