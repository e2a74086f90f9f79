"""The experiments, each a CLI over a library function: compare, study, limits, pareto, robust, contextual, bbob.

An experiment imports the rooms below it (contract, harness, analysis, reporting)
and never another experiment. ``python -m tuners.<name>`` runs each.
"""
