"""The plants the closed loop can run on: registered specs (``docs/design.md#plants``).

* ``"paper"``: the paper's eq. 22, four independent inputs (the default);
* ``"physical"``: the nonholonomic differential drive, two motors, wheels that roll without slip;
* ``"mujoco"``: a MuJoCo model written here (the ``mujoco`` extra; numpy backend only).
"""

from wmr_gym.loops.fast_path import register_direct_calls
from wmr_gym.plants.base import PlantSpec, PlantStep
from wmr_gym.plants.mujoco_robot import MujocoParams, make_mujoco_step
from wmr_gym.plants.paper import eq22_step_kernel, make_paper_step
from wmr_gym.plants.physical import PhysicalParams, make_no_slip_step
from wmr_gym.plants.registry import (
    DEFAULT_PLANT,
    available_plants,
    coerce_model_params,
    plant_spec,
    plant_step,
    register_plant,
)

__all__ = [
    "PlantSpec",
    "PlantStep",
    "PhysicalParams",
    "MujocoParams",
    "DEFAULT_PLANT",
    "available_plants",
    "plant_spec",
    "plant_step",
    "register_plant",
    "coerce_model_params",
]

register_plant(
    PlantSpec(
        name=DEFAULT_PLANT,
        description="the paper's eq. 22: body forces and wheel torques as four independent inputs",
        state=("X", "Y", "theta", "V", "omega", "omega_L", "omega_R"),
        inputs=("F_L", "F_R", "tau_L", "tau_R"),
        make=make_paper_step,
    )
)
register_plant(
    PlantSpec(
        name="physical",
        description="nonholonomic differential drive: two wheel motors, rolling without slip",
        state=("X", "Y", "theta", "V", "omega"),  # the wheel speeds follow the body
        inputs=("tau_L", "tau_R"),
        make=make_no_slip_step,
        params_type=PhysicalParams,
    )
)
register_plant(
    PlantSpec(
        name="mujoco",
        description="a MuJoCo robot (assets/diff_drive.xml): two torque-driven hinge wheels on a floor with friction",
        state=("qpos (9: chassis position, quaternion, two wheel angles)", "qvel (8)"),
        inputs=("tau_L", "tau_R"),
        make=make_mujoco_step,
        params_type=MujocoParams,
        compiled=False,
        extra="mujoco",
    )
)

# the paper's plant step, which the compiled loop calls directly (inlined: wmr_gym.loops.fast_path)
register_direct_calls(adv=eq22_step_kernel)
