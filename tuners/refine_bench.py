"""``python -m tuners.refine_bench``: the entry point of :mod:`tuners.experiments.refine_bench`."""

from tuners.experiments.refine_bench import main

if __name__ == "__main__":
    raise SystemExit(main())
