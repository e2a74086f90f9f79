"""The problems of the RL-versus-metaheuristics study, in three families (docs/design.md#problems-that-discriminate).

* ``paper``: the paper's 11-gain hybrid in the paper's box, on the S-shape, the
  circle, the figure-8, and the S-shape's robust objective (the mean over 8
  sampled plant scenarios). Their names are the task names (``s_shape``, ...),
  as in every earlier study, so their cells keep their keys. Their landscape
  cards say "one basin, optimum on the bounds": tuning there means finding the
  box's walls.
* ``wide``: the same controller in a wide box (kp up to 50, ki and kd up to 20,
  both orders over [0, 1], the six LQR weights over [1e-3, 1e3] on a log scale)
  under an actuator limit, on the S-shape and the figure-8. Unlimited, the wide
  box's best points ask for 877 N of a 4 kg robot. The limit is on the peak body
  force, :data:`WIDE_FORCE_LIMIT` = 60 N: what the paper box's optimum itself
  asks on the S-shape (60.0 N), so the wide box may use any gains but no more
  force than the paper's own solution. A torque limit would leave no feasible
  gains: every LQR loop of eq. 22 asks at least 68.4 N m at start-up (the
  torque floor). Violations go through Deb's rules, as in ``tuners.experiments.limits``.
* ``bsc``: BSC-FOPID (13 parameters) on the figure-8 in its own box, multimodal.

A problem's name is its cell's ``task``; a non-paper problem's definition is part
of its cells' recorded options, so a changed definition never reuses old cells.

Every problem here is of problem version 1 (:data:`wmr_gym.PROBLEM_VERSION`): defined
before the runaway rule (:meth:`wmr_gym.config.SimConfig.runaway_bounds`), which
changes the cost of 14-16 % of random points in the wide box and 1 % in BSC-FOPID's
(and none of 4,000 in the paper's box), so they run with it off and their committed
cells stand. A problem that turns it on records so in its definition.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "StudyProblem",
    "PROBLEMS",
    "FAMILIES",
    "WIDE_BOUNDS",
    "WIDE_LOG_SCALE",
    "WIDE_FORCE_LIMIT",
    "REPORTED",
    "problem",
]

#: The wide box of the lqr_fopid gains (kp, ki, kd, lambda, mu, q1..q4, r_force, r_torque).
WIDE_BOUNDS: tuple[tuple[float, float], ...] = (
    (0.0, 50.0),
    (0.0, 20.0),
    (0.0, 20.0),
    (0.0, 1.0),
    (0.0, 1.0),
    *((1e-3, 1e3),) * 6,
)
WIDE_LOG_SCALE: tuple[str, ...] = ("q1", "q2", "q3", "q4", "r_force", "r_torque")
#: N: the peak body force of the paper box's optimum on the S-shape (module docstring).
WIDE_FORCE_LIMIT = 60.0


@dataclass(frozen=True)
class StudyProblem:
    """A tuning problem of the study: a task under a controller, a box, its scales and limits."""

    name: str
    family: str
    task: str
    controller: str = "lqr_fopid"
    bounds: tuple[tuple[float, float], ...] | None = None
    log_scale: tuple[str, ...] = ()
    constraints: dict[str, float] | None = None
    robust: bool = False
    task_kwargs: dict[str, Any] = field(default_factory=dict)
    runaway: bool = False  # the runaway rule (module docstring): off, as at problem version 1

    @property
    def problem_version(self) -> int:
        """The problem version its cells are keyed by: 1 without the runaway rule, the current one with it."""
        from wmr_gym import PROBLEM_VERSION

        return PROBLEM_VERSION if self.runaway else 1

    @property
    def definition(self) -> dict[str, Any]:
        """What the cell key records of a non-paper problem (empty for the paper's, whose keys predate it)."""
        if self.family == "paper":
            return {}
        out: dict[str, Any] = {"family": self.family, "task": self.task, "controller": self.controller}
        if self.bounds is not None:
            out["bounds"] = [list(b) for b in self.bounds]
        if self.log_scale:
            out["log_scale"] = list(self.log_scale)
        if self.constraints:
            out["constraints"] = dict(self.constraints)
        if self.runaway:
            out["runaway"] = True
        return out

    def options(self) -> dict[str, Any]:
        """``wmr_gym.make_objective`` options of the nominal problem (no constraints)."""
        out: dict[str, Any] = {"controller": self.controller, "sim": {"runaway": self.runaway}}
        if self.bounds is not None:
            out["bounds"] = [list(b) for b in self.bounds]
        if self.log_scale:
            out["log_scale"] = self.log_scale
        if self.task_kwargs:
            out["task_kwargs"] = dict(self.task_kwargs)
        return out

    def describe(self) -> str:
        parts = [self.controller, "the paper's box" if self.bounds is None else "a wide box"]
        if self.log_scale:
            parts.append(f"log scale on {', '.join(self.log_scale)}")
        if self.constraints:
            parts.append(", ".join(f"{k} <= {v:g}" for k, v in self.constraints.items()) + " (Deb's rules)")
        if self.robust:
            parts.append("mean over sampled plant scenarios")
        return f"{self.task}: " + "; ".join(parts)


_WIDE = {"bounds": WIDE_BOUNDS, "log_scale": WIDE_LOG_SCALE, "constraints": {"peak_force": WIDE_FORCE_LIMIT}}

#: Every problem of the study, by name; the paper's first.
PROBLEMS: dict[str, StudyProblem] = {
    p.name: p
    for p in (
        StudyProblem("s_shape", "paper", "s_shape"),
        StudyProblem("circle", "paper", "circle"),
        StudyProblem("figure8", "paper", "figure8"),
        StudyProblem("robust", "paper", "s_shape", robust=True),
        StudyProblem("wide_s_shape", "wide", "s_shape", **_WIDE),
        StudyProblem("wide_figure8", "wide", "figure8", **_WIDE),
        StudyProblem("bsc_figure8", "bsc", "figure8", controller="bsc_fopid"),
        # the settings search's problem (not reported): the wide box on the circle
        StudyProblem("wide_circle", "wide", "circle", **_WIDE),
    )
}
FAMILIES: tuple[str, ...] = ("paper", "wide", "bsc")
#: The problems the study reports (the search's is not one of them).
REPORTED: tuple[str, ...] = tuple(n for n in PROBLEMS if n != "wide_circle")


def problem(name: str) -> StudyProblem:
    """The study problem ``name``; ValueError naming the valid ones."""
    if name not in PROBLEMS:
        raise ValueError(f"unknown study problem {name!r}; valid: {', '.join(PROBLEMS)}")
    return PROBLEMS[name]
