"""``python -m tuners.which``: the entry point of :mod:`tuners.experiments.which`."""

from tuners.experiments.which import main

if __name__ == "__main__":
    raise SystemExit(main())
