"""The paper's comparisons on the WMRTrack simulator: which controllers, and their reproduction.

The controllers themselves are registered in ``wmr_gym`` (``wmr_gym.available_controllers()``):

>>> import wmr_gym
>>> objective = wmr_gym.make_objective("circle", controller="kanayama_lqr")

``python -m baselines.reproduce`` tunes and compares them as the paper does.
"""

from baselines.registry import PAPER_COMPARISON, available_baselines, make_baseline

__all__ = ["PAPER_COMPARISON", "available_baselines", "make_baseline"]
