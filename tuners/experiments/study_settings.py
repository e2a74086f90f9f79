"""The methods of the RL-versus-metaheuristics study, their candidate settings, and the settings it froze.

Every method's own hyperparameters were chosen by one small search
(``python -m tuners.study --search``, docs/design.md#the-rl-study), with the same search
budget for each method: the 4 candidates below, 5 seeds each, 1,000 episodes a
run, on a problem the study does not report (:data:`SEARCH`: the wide box on the
circle, docs/design.md#problems-that-discriminate; the first search, :data:`SEARCH_PAPER`, ran on the
paper's box on the circle at 0.3 m/s). The candidate with the lowest median final
cost won; ties go to the earlier candidate (the default comes first). The winners
are :data:`FROZEN`, fixed before the study ran; the first search's
(:data:`FROZEN_PAPER`) and the defaults are reported beside them.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "METHODS",
    "RL_METHODS",
    "GRADIENT_METHODS",
    "UNAVAILABLE",
    "CANDIDATES",
    "SEARCH",
    "SEARCH_PAPER",
    "FROZEN",
    "FROZEN_PAPER",
    "settings_of",
]

#: The study's methods, metaheuristics and reference optimisers first, then the RL agents.
#: The gradient tuners (docs/design.md#exact-gradients) come last: they joined after the settings search.
METHODS: tuple[str, ...] = (
    "igwo", "gwo", "pso", "cma", "de", "ngopt", "tpe", "random", "ppo", "sac", "td3", "gradient", "difftune",
)  # fmt: skip
RL_METHODS: tuple[str, ...] = ("ppo", "sac", "td3")
GRADIENT_METHODS: tuple[str, ...] = ("gradient", "difftune")
#: Methods the issue names that cannot run here, and why (none since NGOpt's shim, tuners.algorithms.ngopt).
UNAVAILABLE: dict[str, str] = {}

#: Where the settings are searched (not a problem of the study) and at what cost per method: the wide box on
#: the circle (tuners.harness.problems), a problem of the new families that the study does not report.
SEARCH: dict[str, Any] = {"task": "wide_circle", "task_kwargs": {}, "seeds": (0, 1, 2, 3, 4), "budget": 1000}
#: The first search's problem (2026-12-14): the paper's box on the circle at 0.3 m/s, a vertex landscape.
SEARCH_PAPER: dict[str, Any] = {
    "task": "circle",
    "task_kwargs": {"speed": 0.3},
    "seeds": (0, 1, 2, 3, 4),
    "budget": 1000,
}

#: Candidate options per method, the default first (an empty dict is the tuner's own defaults).
CANDIDATES: dict[str, tuple[dict[str, Any], ...]] = {
    "igwo": ({}, {"population": 10}, {"population": 40}, {"population": 80}),
    "gwo": ({}, {"population": 10}, {"population": 40}, {"population": 80}),
    "pso": ({}, {"population": 10}, {"population": 40}, {"population": 80}),
    "cma": ({}, {"population": 10}, {"population": 40}, {"sigma0": 0.15}),
    "de": ({}, {"population": 10}, {"population": 40}, {"population": 80}),
    "ngopt": ({}, {"population": 10}, {"population": 40}, {"population": 80}),
    "tpe": ({}, {"multivariate": True}, {"n_startup_trials": 30}, {"n_startup_trials": 30, "multivariate": True}),
    "random": ({}, {"population": 10}, {"population": 40}, {"population": 80}),
    "ppo": ({}, {"learning_rate": 3e-4}, {"net_arch": (64, 64)}, {"learning_rate": 3e-4, "net_arch": (64, 64)}),
    "sac": ({}, {"ent_coef": 0.01}, {"ent_coef": 0.01, "gradient_steps": 16}, {"ent_coef": 0.001}),
    "td3": ({}, {"action_noise": 0.1}, {"gradient_steps": 16}, {"learning_rate": 3e-4, "net_arch": (256, 256)}),
    "gradient": ({}, {"maxiter": 50}, {"ftol": 1e-9}, {"restarts": 0}),
    "difftune": ({}, {"lr": 0.02}, {"lr": 0.2}, {"max_step": 0.3}),
}

#: The search's winners on SEARCH (``python -m tuners.study --search``, 2026-12-17, 1,068 s wall on 2 cores; its
#: report is docs/results/study_search_wide.md); {} is the default.
FROZEN: dict[str, dict[str, Any]] = {
    "igwo": {"population": 80},
    "gwo": {"population": 10},
    "pso": {},
    "cma": {"sigma0": 0.15},
    "de": {"population": 10},
    "ngopt": {},
    "tpe": {"n_startup_trials": 30},
    "random": {},
    "ppo": {"learning_rate": 3e-4, "net_arch": (64, 64)},
    "sac": {},
    "td3": {},
    "gradient": {},  # not searched (they joined after the search): their defaults
    "difftune": {},
}

#: The first search's winners (2026-12-14, on SEARCH_PAPER; docs/results/study_search.md); ngopt was not in it.
FROZEN_PAPER: dict[str, dict[str, Any]] = {
    "igwo": {"population": 10},
    "gwo": {"population": 40},
    "pso": {"population": 10},
    "cma": {"population": 10},
    "de": {"population": 10},
    "tpe": {},
    "random": {},
    "ppo": {},
    "sac": {"ent_coef": 0.01, "gradient_steps": 16},
    "td3": {},
}


def settings_of(method: str, frozen: bool = True) -> dict[str, Any]:
    """The options the study gives ``method``: the frozen winner, or (``frozen=False``) the defaults."""
    if method not in METHODS:
        raise ValueError(f"unknown study method {method!r}; valid: {list(METHODS)}")
    return dict(FROZEN[method]) if frozen else {}
