"""The built-in controllers: the paper's hybrid LQR-FOPID and the controllers it is compared with.

Each is a :class:`~wmr_gym.controllers.registry.ControllerSpec` registered here
(the baselines' sources and readings: ``docs/design.md``, "Baselines"):

================== ====== =============================================================
name               k      controller
================== ====== =============================================================
lqr_fopid          11     the paper's hybrid, gains of :mod:`wmr_gym.gains` (the default)
paper_gains        13     the paper's published optimum (mu, not printed, = 0); fixed
kanayama_lqr       9      Kanayama et al. 1990 kinematics + the same LQR dynamic loop
integral_backstepping 11  integral action on Kanayama's errors (after [11]) + LQR
bsc_fopid          13     backstepping kinematics + a FOPID per velocity channel (after [5])
pid_lqr            9      the hybrid with lambda = mu = 0 (D^0 = identity)
pid_lqr_integer    9      the hybrid with lambda = mu = 1 (a true PID)
rpp                15     Nav2's Regulated Pure Pursuit on the clock + BSC-FOPID's velocity loop
rpp_nav2           16     Nav2's Regulated Pure Pursuit as Nav2 runs it, on the path + the velocity loop
stanley            14     Stanley (Thrun et al. 2006) for a differential drive + the velocity loop
mppi               16     Nav2's MPPI (sampling MPC, compiled) + the velocity loop
nmpc               6      a nonlinear MPC on the problem's plant model (CasADi, the ``mpc`` extra; numpy only)
================== ====== =============================================================
"""

from __future__ import annotations

import numpy as np

from wmr_gym.controllers.backstepping import BacksteppingKinematics
from wmr_gym.controllers.base import CascadeController
from wmr_gym.controllers.fopid import fopid_kinematics_step
from wmr_gym.controllers.fopid_velocity import FOPIDVelocityDynamics
from wmr_gym.controllers.hybrid import HybridController
from wmr_gym.controllers.lqr_tracking import LQRDynamics, lqr_dynamics_step
from wmr_gym.controllers.mppi import (
    MPPI_BOUNDS,
    MPPI_DEFAULT,
    MPPI_PARAMS,
    MPPIController,
    MPPIKinematics,
    MPPISettings,
)
from wmr_gym.controllers.pursuit import RPP_DEFAULT, RPP_PARAMS, RegulatedPurePursuit
from wmr_gym.controllers.pursuit_nav2 import NAV2_RPP_PARAMETERS, NAV2_RPP_PARAMS, Nav2RPPController
from wmr_gym.controllers.registry import ControllerSpec, Param, register_controller
from wmr_gym.controllers.stanley import STANLEY_DEFAULT, STANLEY_PARAMS, StanleyKinematics
from wmr_gym.gains import DEFAULT_GAIN_BOUNDS, GAIN_NAMES, HYBRID_PARAM_NAMES, PAPER_HYBRID_PARAMS, expand_gains
from wmr_gym.loops.fast_path import register_direct_calls

__all__ = ["mppi_spec"]

_ANY, _ORDER, _WEIGHT, _POSITIVE = "(-inf, inf)", "[0, 1]", "[0, inf)", "(0, inf)"
_B = np.array(DEFAULT_GAIN_BOUNDS)
_P = PAPER_HYBRID_PARAMS
_HYBRID_DOMAIN = (_ANY,) * 3 + (_ORDER,) * 2 + (_WEIGHT,) * 4 + (_POSITIVE,) * 2
_LQR_NAMES = GAIN_NAMES[5:]
_LQR_BOUNDS = tuple(map(tuple, _B[5:]))
_LQR_DOMAIN = _HYBRID_DOMAIN[5:]
_LQR_DEFAULT = tuple(_P[5:9]) + ((_P[9] + _P[10]) / 2, (_P[11] + _P[12]) / 2)
_BS_NAMES = ("k1", "k2", "k3")
_BS_BOUNDS = ((0.0, 5.0), (0.0, 400.0), (0.0, 40.0))
_BS_DEFAULT = (1.0, 100.0, 10.0)
_FOPID_CH = (
    ("kp", (0.0, 20.0), 5.0, _ANY),
    ("ki", (0.0, 20.0), 1.0, _ANY),
    ("kd", (0.0, 2.0), 0.05, _ANY),
    ("lambda", (0.0, 1.0), 0.5, _ORDER),
    ("mu", (0.0, 1.0), 0.5, _ORDER),
)


def _lqr(p: np.ndarray, robot, config) -> LQRDynamics:
    """The LQR loop from (n, 6) [q1..q4, r_force, r_torque]."""
    full = expand_gains(np.concatenate([np.zeros((p.shape[0], 5)), p], axis=1))
    return LQRDynamics(full[:, 5:9], full[:, 9:13], robot, config)


def _kanayama(p, robot, config):
    kin = np.concatenate([p[:, :3], np.zeros((p.shape[0], 2))], axis=1)
    return CascadeController(BacksteppingKinematics(kin), _lqr(p[:, 3:], robot, config), p.shape[0])


def _integral_backstepping(p, robot, config):
    return CascadeController(BacksteppingKinematics(p[:, :5]), _lqr(p[:, 5:], robot, config), p.shape[0])


def _rpp(p, robot, config):
    return CascadeController(RegulatedPurePursuit(p[:, :5]), FOPIDVelocityDynamics(p[:, 5:], robot), p.shape[0])


def _rpp_nav2(p, robot, config):
    k = len(NAV2_RPP_PARAMS)
    return Nav2RPPController(p[:, :k], FOPIDVelocityDynamics(p[:, k:], robot))


def _stanley(p, robot, config):
    return CascadeController(StanleyKinematics(p[:, :4]), FOPIDVelocityDynamics(p[:, 4:], robot), p.shape[0])


#: The velocity loop of the deployed trackers: BSC-FOPID's, one FOPID per velocity channel (a robot base).
_VEL_PARAMS = tuple(
    Param(f"{n}_{ch}", lo, hi, d, dom, doc=f"the {what} channel's FOPID")
    for ch, what in (("v", "speed"), ("w", "turn rate"))
    for n, (lo, hi), d, dom in _FOPID_CH
)


def _bsc_fopid(p, robot, config):
    kin = np.concatenate([p[:, :3], np.zeros((p.shape[0], 2))], axis=1)
    return CascadeController(BacksteppingKinematics(kin), FOPIDVelocityDynamics(p[:, 3:], robot), p.shape[0])


def _orders_fixed(order: float):
    def build(p, robot, config):
        g = np.concatenate([p[:, :3], np.full((p.shape[0], 2), order), p[:, 3:]], axis=1)
        return HybridController.from_gains(g, robot, config)

    return build


def _params(names, bounds, defaults, domains, docs=None, log=False) -> tuple[Param, ...]:
    """Param records of parallel sequences (the paper's gain tables are laid out that way)."""
    docs = docs or ("",) * len(names)
    return tuple(Param(n, float(b[0]), float(b[1]), float(d), dom, log, doc)
                 for n, b, d, dom, doc in zip(names, bounds, defaults, domains, docs, strict=True))  # fmt: skip


_PID_PARAMS = _params(GAIN_NAMES[:3], _B[:3], _P[:3], (_ANY,) * 3, ("FOPID proportional gain", "FOPID integral gain",
                                                                     "FOPID derivative gain"))  # fmt: skip
_ORDER_PARAMS = _params(GAIN_NAMES[3:5], _B[3:5], _P[3:5], (_ORDER,) * 2,
                        ("fractional order of the integral", "fractional order of the derivative"))  # fmt: skip
_LQR_PARAMS = _params(_LQR_NAMES, _LQR_BOUNDS, _LQR_DEFAULT, _LQR_DOMAIN,
                      ("LQR state weight on V", "LQR state weight on omega", "LQR state weight on omega_L",
                       "LQR state weight on omega_R", "LQR input weight on the forces",
                       "LQR input weight on the torques"))  # fmt: skip
_BS_PARAMS = _params(_BS_NAMES, _BS_BOUNDS, _BS_DEFAULT, (_ANY,) * 3,
                     ("backstepping gain on e1", "backstepping gain on e2", "backstepping gain on e3"))  # fmt: skip
_RPP_PARAMS = _params(RPP_PARAMS, ((0.1, 5.0), (0.05, 1.0), (0.2, 3.0), (0.1, 3.0), (0.0, 5.0)), RPP_DEFAULT,
                      (_POSITIVE, _POSITIVE, _POSITIVE, _POSITIVE, _ANY),
                      ("s: lookahead per m/s of the reference", "m: the lookahead's lower clamp",
                       "m: the lookahead's upper clamp", "m: slower on tighter arcs",
                       "1/s: speed gain on the along-track error"))  # fmt: skip
_STANLEY_PARAMS = _params(STANLEY_PARAMS, ((0.0, 10.0), (0.01, 5.0), (0.0, 10.0), (0.0, 5.0)), STANLEY_DEFAULT,
                          (_ANY, _POSITIVE, _ANY, _ANY))  # fmt: skip


def _ablation(name: str, label: str, description: str, order: float) -> ControllerSpec:
    return ControllerSpec.from_params(name, label, description, _PID_PARAMS + _LQR_PARAMS, _orders_fixed(order))


_SPECS = (
    ControllerSpec.from_params(
        "lqr_fopid",
        "LQR-FOPID (the paper's hybrid)",
        "FOPID kinematic loop + LQR dynamic loop with feed-forward; the 11-dim gain vector.",
        _PID_PARAMS + _ORDER_PARAMS + _LQR_PARAMS,
        lambda p, robot, config: HybridController.from_gains(p, robot, config),
    ),
    ControllerSpec.from_params(
        "paper_gains",
        "LQR-FOPID, paper's published optimum",
        "The 13 published values (mu, not printed, taken as 0), run exactly; not tuned.",
        _params(
            HYBRID_PARAM_NAMES,
            tuple(map(tuple, _B[:9])) + (tuple(_B[9]),) * 2 + (tuple(_B[10]),) * 2,
            _P,
            _HYBRID_DOMAIN[:9] + (_POSITIVE,) * 4,
        ),  # fmt: skip
        lambda p, robot, config: HybridController(p, robot, config),
        tunable=False,
    ),
    ControllerSpec.from_params(
        "kanayama_lqr",
        "Kanayama backstepping + LQR",
        "Kanayama et al. 1990 on the kinematic loop, the same LQR dynamic loop as the hybrid.",
        _BS_PARAMS + _LQR_PARAMS,
        _kanayama,
    ),
    ControllerSpec.from_params(
        "integral_backstepping",
        "integral backstepping + LQR (after [11])",
        "Integral action on Kanayama's errors (standing for Rabbani and Memon 2021), same LQR loop.",
        _BS_PARAMS
        + _params(
            ("ki1", "ki2"),
            ((0.0, 2.0), (0.0, 2.0)),
            (0.2, 0.2),
            (_ANY,) * 2,
            ("integral gain on e1", "integral gain on e2"),
        )  # fmt: skip
        + _LQR_PARAMS,
        _integral_backstepping,
    ),
    ControllerSpec.from_params(
        "bsc_fopid",
        "BSC-FOPID (after [5])",
        "Backstepping kinematic loop, one FOPID per velocity channel on the dynamic loop (Xu et al. 2022).",
        _BS_PARAMS + _VEL_PARAMS,
        _bsc_fopid,
    ),
    ControllerSpec.from_params(
        "rpp",
        "Regulated Pure Pursuit on the clock + velocity FOPIDs",
        "Nav2's RPP (lookahead scaled by speed, curvature regulation) on the reference's clock, on BSC-FOPID's "
        "velocity loop.",
        _RPP_PARAMS + _VEL_PARAMS,
        _rpp,
    ),
    ControllerSpec.from_params(
        "rpp_nav2",
        "Regulated Pure Pursuit as Nav2 runs it (on the path) + velocity FOPIDs",
        "Nav2's RPP step for step on the reference's path (carrot on the path, measured-speed lookahead, "
        "min-speed floor, rotate to heading, approach scaling), on BSC-FOPID's velocity loop.",
        (*NAV2_RPP_PARAMETERS, *_VEL_PARAMS),
        _rpp_nav2,
        gradient=False,
    ),
    ControllerSpec.from_params(
        "stanley",
        "Stanley (differential drive) + velocity FOPIDs",
        "Thrun et al. 2006's steering law as a heading target, on BSC-FOPID's velocity loop.",
        _STANLEY_PARAMS + _VEL_PARAMS,
        _stanley,
    ),
    _ablation(
        "pid_lqr",
        "PID-LQR ablation (lambda = mu = 0)",
        "The hybrid with the fractional orders fixed at 0: D^0 is the identity.",
        0.0,
    ),
    _ablation(
        "pid_lqr_integer",
        "PID-LQR ablation (lambda = mu = 1)",
        "The hybrid with integer orders 1: a true integral and derivative, isolating the fractional orders.",
        1.0,
    ),
)


def mppi_spec(settings: MPPISettings | None = None, name: str = "mppi") -> ControllerSpec:
    """MPPI's spec with these settings: pass it to ``make_objective(controller=...)`` or register it under another
    name.

    Parameters
    ----------
    settings : MPPISettings, optional
        The sampler's samples, horizon, model step, limits and seed; None gives Nav2's defaults.
    name : str
        The spec's name (a registered name must be unique: use another to register a second MPPI).

    Returns
    -------
    ControllerSpec
        MPPI's six tunable weights and the velocity loop's parameters, compiled, with no exact gradient.
    """
    st = settings or MPPISettings()
    k = len(MPPI_PARAMS)

    def build(p, robot, config):
        kin = MPPIKinematics(p[:, :k], st)
        return MPPIController(kin, FOPIDVelocityDynamics(p[:, k:], robot), p.shape[0])

    mppi = _params(MPPI_PARAMS, MPPI_BOUNDS, MPPI_DEFAULT, (_POSITIVE, _WEIGHT, _POSITIVE, _POSITIVE, _WEIGHT, _WEIGHT),
                   log=True)  # fmt: skip
    return ControllerSpec.from_params(
        name,
        "MPPI sampler (Nav2's), own cost + velocity FOPIDs",
        f"Nav2's MPPI sampler ({st.samples:,} samples x {st.horizon} steps) on its own tracking cost (not Nav2's "
        "critics), on BSC-FOPID's velocity loop; compiled.",
        mppi + _VEL_PARAMS,
        build,
        gradient=False,
    )


def _nmpc(p, robot, config, plant):
    from wmr_gym.controllers.nmpc import NMPCController, settings_for_plant

    return NMPCController(p, robot, config, settings=settings_for_plant(plant))


def _nmpc_spec() -> ControllerSpec:
    from wmr_gym.controllers.nmpc import NMPC_BOUNDS, NMPC_DEFAULT, NMPC_PARAMS

    return ControllerSpec.from_params(
        "nmpc",
        "nonlinear MPC (CasADi)",
        "Multiple-shooting NMPC on the problem's own plant model and motor limits, 10 samples ahead; its weights "
        "are tuned.",
        _params(NMPC_PARAMS, NMPC_BOUNDS, NMPC_DEFAULT, (_WEIGHT,) * len(NMPC_PARAMS), log=True),
        _nmpc,
        plant_aware=True,
    )


for _spec in (*_SPECS, mppi_spec(), _nmpc_spec()):
    register_controller(_spec)

# the paper's law pair, which the compiled loop calls directly (inlined: wmr_gym.loops.fast_path)
register_direct_calls(kin=fopid_kinematics_step, dyn=lqr_dynamics_step)
