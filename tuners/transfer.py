"""``python -m tuners.transfer``: the entry point of :mod:`tuners.experiments.transfer`."""

from tuners.experiments.transfer import main

if __name__ == "__main__":
    raise SystemExit(main())
