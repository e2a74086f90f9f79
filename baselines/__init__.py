"""Baseline controllers the paper compares against, on the WMRTrack simulator.

>>> from baselines import available_baselines, make_baseline_objective
>>> objective = make_baseline_objective("kanayama_lqr", "circle")
"""

from baselines.registry import (
    Baseline,
    BaselineObjective,
    available_baselines,
    make_baseline,
    make_baseline_objective,
    register_baseline,
)

__all__ = [
    "Baseline",
    "BaselineObjective",
    "available_baselines",
    "make_baseline",
    "make_baseline_objective",
    "register_baseline",
]
