"""Controllers that run on the simulator through :class:`Controller`, and their registry."""

from wmr_gym.controllers import catalog as _catalog  # noqa: E402,F401  (registers the built-ins)
from wmr_gym.controllers.backstepping import BacksteppingKinematics
from wmr_gym.controllers.base import CascadeController, Controller, DynamicLaw, KinematicLaw, LawKernel
from wmr_gym.controllers.fopid import FOPIDKinematics, fopid
from wmr_gym.controllers.fopid_velocity import FOPIDVelocityDynamics
from wmr_gym.controllers.hybrid import HybridController
from wmr_gym.controllers.lqr_tracking import LQRDynamics
from wmr_gym.controllers.registry import (
    DEFAULT_CONTROLLER,
    ControllerSpec,
    Param,
    available_controllers,
    controller_spec,
    register_controller,
)

__all__ = [
    "Controller",
    "KinematicLaw",
    "DynamicLaw",
    "CascadeController",
    "LawKernel",
    "FOPIDKinematics",
    "fopid",
    "LQRDynamics",
    "HybridController",
    "BacksteppingKinematics",
    "FOPIDVelocityDynamics",
    "ControllerSpec",
    "Param",
    "DEFAULT_CONTROLLER",
    "available_controllers",
    "controller_spec",
    "register_controller",
]
