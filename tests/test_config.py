import pytest

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams, SimConfig, check_config_kwargs


@pytest.mark.parametrize(
    ("cls", "kwargs", "match"),
    [
        (RobotParams, {"mass": -1.0}, "mass"),
        (RobotParams, {"friction": float("nan")}, "friction"),
        (PlantOptions, {"mass_factor": -0.5}, "mass_factor"),
        (PlantOptions, {"pose_noise_sd": -1e-3}, "pose_noise_sd"),
        (PlantOptions, {"torque_limit": 0.0}, "torque_limit"),
        (ControllerConfig, {"lookahead": 0.0}, "lookahead"),
        (SimConfig, {"dt": 0.0}, "dt"),
        (SimConfig, {"mse_weights": (1.0, 1.0)}, "mse_weights"),
    ],
)
def test_bad_fields_raise_naming_the_field(cls, kwargs, match):
    with pytest.raises(ValueError, match=match):
        cls(**kwargs)


def test_unknown_fields_list_the_valid_ones():
    with pytest.raises(ValueError, match="valid fields: .*wheel_radius"):
        check_config_kwargs(RobotParams, {"wheelradius": 0.1})


def test_configs_are_frozen():
    with pytest.raises(AttributeError):
        SimConfig().dt = 0.1


def test_mismatch_factors_build_the_plant_robot():
    plant = PlantOptions(mass_factor=2.0, inertia_factor=0.5, friction_factor=3.0).plant_params(RobotParams())
    assert (plant.mass, plant.inertia, plant.friction) == pytest.approx((8.0, 1.25, 0.15))
