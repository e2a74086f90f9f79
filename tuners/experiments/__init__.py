"""The experiments, each a CLI over a library function: compare, study, limits, pareto, robust, contextual, bbob,
transfer (grids of cells, through the driver :mod:`tuners.harness.experiment`), and tune (one robot's job).

An experiment imports the rooms below it (contract, harness, analysis, reporting)
and never another experiment. ``python -m tuners.<name>`` runs each.
"""

#: Every experiment's name: its module here and its entry point ``python -m tuners.<name>``.
EXPERIMENTS = (
    "compare", "study", "limits", "pareto", "robust", "contextual", "bbob", "transfer", "which", "refine_bench",
)  # fmt: skip
#: Every command of the package: the experiments, ``tune`` (one robot's job) and ``refine`` (on the robot)
#: (``python -m tuners.<name>``, ``wmrtrack <name>``).
COMMANDS = (*EXPERIMENTS, "tune", "refine")
