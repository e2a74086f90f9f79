"""Controllers that run on the simulator through :class:`Controller`."""

from wmr_gym.controllers.base import CascadeController, Controller, DynamicLaw, KinematicLaw
from wmr_gym.controllers.fopid import FOPIDKinematics, fopid
from wmr_gym.controllers.hybrid import HybridController
from wmr_gym.controllers.lqr_tracking import LQRDynamics

__all__ = [
    "Controller",
    "KinematicLaw",
    "DynamicLaw",
    "CascadeController",
    "FOPIDKinematics",
    "fopid",
    "LQRDynamics",
    "HybridController",
]
