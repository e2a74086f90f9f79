"""The controllers the paper compares against, as registered in :mod:`wmr_gym`.

Every controller (the paper's hybrid and each baseline) is a
:class:`wmr_gym.ControllerSpec` in ``wmr_gym``'s registry, so any of them runs
through ``wmr_gym.make_objective(task, controller=name)`` and
``gym.make("WMRTrack-v0", controller=name)``. This module names which of them the
reproduction (``python -m baselines.reproduce``) sets side by side.
"""

from __future__ import annotations

from wmr_gym.controllers import ControllerSpec, controller_spec

__all__ = ["PAPER_COMPARISON", "NMPC_ROWS", "NMPC_TUNER", "available_baselines", "make_baseline"]

#: The reproduction's controllers, in the order of its tables.
PAPER_COMPARISON: tuple[str, ...] = (
    "lqr_fopid",
    "paper_gains",
    "kanayama_lqr",
    "integral_backstepping",
    "bsc_fopid",
    "pid_lqr",
    "pid_lqr_integer",
)


#: The yardstick's rows beside them (the ``mpc`` extra): the NMPC at its default weights, and tuned.
NMPC_ROWS: tuple[str, ...] = ("nmpc_default", "nmpc")
#: The NMPC's weights are tuned by CMA-ES at a small budget of its own (its episodes cost seconds).
NMPC_TUNER = "cma"


def available_baselines() -> tuple[str, ...]:
    """The controllers of the reproduction (all registered in ``wmr_gym``)."""
    return PAPER_COMPARISON


def make_baseline(name: str) -> ControllerSpec:
    """The spec of a reproduction controller; unknown names list the valid ones."""
    if name not in PAPER_COMPARISON:
        raise ValueError(f"unknown baseline {name!r}; available baselines: {list(PAPER_COMPARISON)}")
    return controller_spec(name)
