"""The baseline registry: controllers the paper compares against, on the same simulator.

Each :class:`Baseline` names its parameters, their bounds and reasonable
defaults, and builds a batched :class:`wmr_gym.Controller` from an (n, k) array.
``make_baseline_objective`` scores parameter vectors on a task with exactly the
plant, control period and cost of ``wmr_gym.make_objective``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from baselines.backstepping import BacksteppingKinematics
from baselines.fopid_dynamics import FOPIDVelocityDynamics
from wmr_gym import PAPER_HYBRID_PARAMS
from wmr_gym.config import ControllerConfig, RobotParams
from wmr_gym.controllers import CascadeController, Controller, HybridController, LQRDynamics
from wmr_gym.gains import DEFAULT_GAIN_BOUNDS, GAIN_NAMES, expand_gains
from wmr_gym.problem import TuningProblem, make_problem
from wmr_gym.simulator import SimResult

__all__ = [
    "Baseline",
    "BaselineObjective",
    "register_baseline",
    "make_baseline",
    "available_baselines",
    "make_baseline_objective",
]

Builder = Callable[[np.ndarray, RobotParams, ControllerConfig], Controller]


@dataclass(frozen=True)
class Baseline:
    """A controller with a parameter vector.

    ``bounds`` (k, 2) is its search box; ``default`` reasonable hand-picked values;
    ``tunable=False`` for a fixed controller (the paper's published optimum).
    """

    name: str
    label: str
    description: str
    param_names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    default: tuple[float, ...]
    build: Builder
    tunable: bool = True

    def controller(self, params, robot: RobotParams | None = None, config: ControllerConfig | None = None):
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != len(self.param_names):
            raise ValueError(f"{self.name} takes {len(self.param_names)} parameters {self.param_names}, got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"{self.name} parameters must be finite")
        return self.build(p, robot or RobotParams(), config or ControllerConfig())


class BaselineObjective:
    """(n, k) parameters of a baseline -> (n,) costs on a :class:`TuningProblem`."""

    def __init__(self, baseline: Baseline, problem: TuningProblem, seed: int = 0) -> None:
        self.baseline = baseline
        self.problem = problem
        self.bounds = np.array(baseline.bounds, dtype=float)
        self.seed = int(seed)

    def evaluate(self, params, *, record: bool = False) -> SimResult:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        seeds = [self.seed] * p.shape[0] if self.problem.plant.noisy else None
        ctrl = self.baseline.controller(p, self.problem.robot, self.problem.controller)
        return self.problem.run(ctrl, seeds=seeds, record=record)

    def __call__(self, params) -> np.ndarray:
        return self.evaluate(params).cost


_REGISTRY: dict[str, Baseline] = {}


def register_baseline(baseline: Baseline, *, overwrite: bool = False) -> None:
    if baseline.name in _REGISTRY and not overwrite:
        raise ValueError(f"baseline {baseline.name!r} is already registered (pass overwrite=True to replace it)")
    _REGISTRY[baseline.name] = baseline


def available_baselines() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def make_baseline(name: str) -> Baseline:
    if name not in _REGISTRY:
        raise ValueError(f"unknown baseline {name!r}; available baselines: {list(available_baselines())}")
    return _REGISTRY[name]


def make_baseline_objective(name: str, task="s_shape", *, seed: int = 0, **options) -> BaselineObjective:
    """Like ``wmr_gym.make_objective`` (same options) for a named baseline."""
    return BaselineObjective(make_baseline(name), make_problem(task, **options), seed=seed)


# --- the baselines -------------------------------------------------------------------

_B = np.array(DEFAULT_GAIN_BOUNDS)
_LQR_NAMES = GAIN_NAMES[5:]
_LQR_BOUNDS = tuple(map(tuple, _B[5:]))
_P = PAPER_HYBRID_PARAMS
_LQR_DEFAULT = tuple(_P[5:9]) + ((_P[9] + _P[10]) / 2, (_P[11] + _P[12]) / 2)
_BS_NAMES = ("k1", "k2", "k3")
_BS_BOUNDS = ((0.0, 5.0), (0.0, 400.0), (0.0, 40.0))
_BS_DEFAULT = (1.0, 100.0, 10.0)


def _lqr(p: np.ndarray, robot, config) -> LQRDynamics:
    g = np.concatenate([np.zeros((p.shape[0], 5)), p], axis=1)
    full = expand_gains(g)
    return LQRDynamics(full[:, 5:9], full[:, 9:13], robot, config)


def _kanayama(p, robot, config):
    kin = np.concatenate([p[:, :3], np.zeros((p.shape[0], 2))], axis=1)
    return CascadeController(BacksteppingKinematics(kin), _lqr(p[:, 3:], robot, config), p.shape[0])


def _integral_backstepping(p, robot, config):
    return CascadeController(BacksteppingKinematics(p[:, :5]), _lqr(p[:, 5:], robot, config), p.shape[0])


def _bsc_fopid(p, robot, config):
    kin = np.concatenate([p[:, :3], np.zeros((p.shape[0], 2))], axis=1)
    return CascadeController(BacksteppingKinematics(kin), FOPIDVelocityDynamics(p[:, 3:], robot), p.shape[0])


def _orders_fixed(order: float) -> Builder:
    def build(p, robot, config):
        n = p.shape[0]
        g = np.concatenate([p[:, :3], np.full((n, 2), order), p[:, 3:]], axis=1)
        return HybridController.from_gains(g, robot, config)

    return build


_FOPID_V = (("kp", (0.0, 20.0), 5.0), ("ki", (0.0, 20.0), 1.0), ("kd", (0.0, 2.0), 0.05))
_ORDERS = (("lambda", (0.0, 1.0), 0.5), ("mu", (0.0, 1.0), 0.5))
_FOPID_CH = _FOPID_V + _ORDERS
_PID = tuple(zip(GAIN_NAMES[:3], map(tuple, _B[:3]), _P[:3], strict=True))

register_baseline(
    Baseline(
        name="lqr_fopid",
        label="LQR-FOPID (ours, tuned)",
        description="The paper's hybrid controller with the 11-dim gain vector, tuned by the harness.",
        param_names=GAIN_NAMES,
        bounds=DEFAULT_GAIN_BOUNDS,
        default=tuple(_P[:9]) + _LQR_DEFAULT[4:],
        build=lambda p, robot, config: HybridController.from_gains(p, robot, config),
    )
)
register_baseline(
    Baseline(
        name="paper_gains",
        label="LQR-FOPID, paper's published optimum",
        description="The 13 published values (mu, not printed, taken as 0), run exactly.",
        param_names=tuple(HybridController.param_names),
        bounds=tuple((float(v), float(v)) for v in _P),
        default=tuple(float(v) for v in _P),
        build=lambda p, robot, config: HybridController(p, robot, config),
        tunable=False,
    )
)
register_baseline(
    Baseline(
        name="kanayama_lqr",
        label="Kanayama backstepping + LQR",
        description="Kanayama et al. 1990 on the kinematic loop, the same LQR dynamic loop as ours.",
        param_names=_BS_NAMES + _LQR_NAMES,
        bounds=_BS_BOUNDS + _LQR_BOUNDS,
        default=_BS_DEFAULT + _LQR_DEFAULT,
        build=_kanayama,
    )
)
register_baseline(
    Baseline(
        name="integral_backstepping",
        label="integral backstepping + LQR (after [11])",
        description="Integral action on Kanayama's errors (standing for Rabbani and Memon 2021), same LQR loop.",
        param_names=_BS_NAMES + ("ki1", "ki2") + _LQR_NAMES,
        bounds=_BS_BOUNDS + ((0.0, 2.0), (0.0, 2.0)) + _LQR_BOUNDS,
        default=_BS_DEFAULT + (0.2, 0.2) + _LQR_DEFAULT,
        build=_integral_backstepping,
    )
)
register_baseline(
    Baseline(
        name="bsc_fopid",
        label="BSC-FOPID (after [5])",
        description="Backstepping kinematic loop, one FOPID per velocity channel on the dynamic loop (Xu et al. 2022).",
        param_names=_BS_NAMES + tuple(f"{n}_v" for n, _, _ in _FOPID_CH) + tuple(f"{n}_w" for n, _, _ in _FOPID_CH),
        bounds=_BS_BOUNDS + tuple(b for _, b, _ in _FOPID_CH) * 2,
        default=_BS_DEFAULT + tuple(d for _, _, d in _FOPID_CH) * 2,
        build=_bsc_fopid,
    )
)
register_baseline(
    Baseline(
        name="pid_lqr",
        label="PID-LQR ablation (lambda = mu = 0)",
        description="Ours with the fractional orders fixed at 0 (what the issue asks): D^0 is the identity.",
        param_names=GAIN_NAMES[:3] + _LQR_NAMES,
        bounds=tuple(b for _, b, _ in _PID) + _LQR_BOUNDS,
        default=tuple(d for _, _, d in _PID) + _LQR_DEFAULT,
        build=_orders_fixed(0.0),
    )
)
register_baseline(
    Baseline(
        name="pid_lqr_integer",
        label="PID-LQR ablation (lambda = mu = 1)",
        description="Ours with integer orders 1: a true integral and derivative, isolating the fractional orders.",
        param_names=GAIN_NAMES[:3] + _LQR_NAMES,
        bounds=tuple(b for _, b, _ in _PID) + _LQR_BOUNDS,
        default=tuple(d for _, _, d in _PID) + _LQR_DEFAULT,
        build=_orders_fixed(1.0),
    )
)
