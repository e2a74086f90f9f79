"""A controller's parameters are one :class:`wmr_gym.Param` record each, and a spec gives them back."""

from __future__ import annotations

import pytest

from wmr_gym import ControllerSpec, Param, available_controllers, controller_spec


@pytest.mark.parametrize("name", available_controllers())
def test_every_spec_rebuilds_from_its_param_records(name):
    spec = controller_spec(name)
    flags = {"tunable": spec.tunable, "gradient": spec.gradient, "plant_aware": spec.plant_aware}
    again = ControllerSpec.from_params(spec.name, spec.label, spec.description, spec.params, spec.build, **flags)
    for field in ("param_names", "bounds", "default", "domain", "log_scale", "docs"):
        assert getattr(again, field) == getattr(spec, field), field


def test_a_param_outside_its_domain_is_refused_naming_it():
    with pytest.raises(ValueError, match="gain"):
        ControllerSpec.from_params("bad", "bad", "", (Param("gain", -1.0, 1.0, 0.5, "[0, inf)"),), lambda *a: None)


def test_the_builtins_say_what_each_tuned_parameter_is():
    for name in ("lqr_fopid", "bsc_fopid", "rpp", "rpp_nav2", "kanayama_lqr"):
        assert all(p.doc for p in controller_spec(name).params), name
