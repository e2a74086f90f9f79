"""The experiments, each a CLI over a library function: compare, study, limits, pareto, robust, contextual, bbob,
transfer.

An experiment imports the rooms below it (contract, harness, analysis, reporting)
and never another experiment. ``python -m tuners.<name>`` runs each.
"""

#: Every experiment's name: its module here and its entry point ``python -m tuners.<name>``.
EXPERIMENTS = ("compare", "study", "limits", "pareto", "robust", "contextual", "bbob", "transfer")
