"""Log-scale search spaces: the map, the spec's checks, the env, and rows in physical values."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from tuners.harness.cells import CellSpec, run_cell
from tuners.harness.problems import WIDE_BOUNDS, WIDE_LOG_SCALE
from wmr_gym.search_space import SearchSpace, make_search_space, search_view


def _wide_space():
    names = wmr_gym.make_objective("s_shape").param_names
    return make_search_space(names, WIDE_BOUNDS, WIDE_LOG_SCALE)


def test_log_parameters_map_log_affinely_and_round_trip():
    space = _wide_space()
    u = np.random.default_rng(0).random((50, 11))
    x = space.from_unit(u)
    assert np.all(x >= space.bounds[:, 0]) and np.all(x <= space.bounds[:, 1])
    np.testing.assert_allclose(space.to_unit(x), u, atol=1e-12)
    mid = space.from_unit(np.full(11, 0.5))
    assert mid[5] == pytest.approx(1.0)  # the geometric middle of [1e-3, 1e3]
    assert mid[0] == pytest.approx(25.0)  # kp stays linear
    # every decade gets the same share of the box
    np.testing.assert_allclose(
        np.log10(space.from_unit(np.linspace(0, 1, 7)[:, None] * np.ones(11))[:, 6]), range(-3, 4)
    )


def test_an_all_linear_space_hands_tuners_the_objective_and_its_physical_bounds():
    objective = wmr_gym.make_objective("s_shape")
    view = search_view(objective)
    assert not view.unit and view.target is objective
    np.testing.assert_array_equal(view.bounds, objective.bounds)
    a = np.linspace(-1, 1, 11)
    lo, hi = objective.bounds[:, 0], objective.bounds[:, 1]
    np.testing.assert_array_equal(objective.space.from_action(a), lo + 0.5 * (a + 1.0) * (hi - lo))


@pytest.mark.parametrize(
    "log_scale, message",
    [
        (("kp",), "kp \\(lower bound 0\\)"),
        (("q1", "nope"), "unknown parameter\\(s\\) \\['nope'\\]"),
        ((1, 2), "names or 11 bools"),
    ],
)
def test_a_bad_log_scale_is_refused_by_the_spec(log_scale, message):
    with pytest.raises(ValueError, match=message):
        wmr_gym.make_objective("s_shape", log_scale=log_scale)


def test_a_registered_spec_with_a_log_parameter_at_zero_is_refused():
    spec = wmr_gym.controller_spec("lqr_fopid")
    with pytest.raises(ValueError, match="controller 'lqr_fopid': a log-scale parameter needs a lower bound > 0"):
        dataclasses.replace(spec, log_scale=("kd",))
    with pytest.raises(ValueError, match="lower bound > 0"):
        SearchSpace(np.array([[-1.0, 1.0]]), np.array([True]), ("x",))


def test_the_env_maps_actions_log_affinely_and_reports_physical_gains():
    env = gym.make("WMRTrack-v0", bounds=WIDE_BOUNDS, log_scale=WIDE_LOG_SCALE)
    env.reset(seed=0)
    *_, info = env.step(np.zeros(11, dtype=np.float32))
    assert info["gains"][5] == pytest.approx(1.0) and info["gains"][0] == pytest.approx(25.0)
    vec = gym.make_vec("WMRTrack-v0", num_envs=2, bounds=WIDE_BOUNDS, log_scale=WIDE_LOG_SCALE)
    vec.reset(seed=0)
    *_, infos = vec.step(np.array([[-1.0] * 11, [1.0] * 11], dtype=np.float32))
    np.testing.assert_allclose(infos["gains"], np.array(WIDE_BOUNDS).T, rtol=1e-12)


def test_a_log_scaled_cell_searches_the_unit_box_and_stores_physical_gains():
    problem = {"bounds": [list(b) for b in WIDE_BOUNDS], "log_scale": list(WIDE_LOG_SCALE)}
    row = run_cell(CellSpec("random", "s_shape", 0, 40, {"population": 20}, problem))
    gains = np.array(row.best_gains)
    b = np.array(WIDE_BOUNDS)
    assert np.all(gains >= b[:, 0]) and np.all(gains <= b[:, 1])
    assert gains[5:].max() > 1.0  # physical weights, not unit-box coordinates
    objective = wmr_gym.make_objective("s_shape", **problem)
    assert objective(gains[None])[0] == pytest.approx(row.best_cost, rel=1e-9)


def test_the_domain_check_holds_open_and_closed_ends_exactly():
    """An open end refuses its own value and takes the next float; a closed end takes its value (lqr_fopid:
    lambda in [0, 1], r_force in (0, inf))."""
    spec = wmr_gym.controller_spec("lqr_fopid")
    names = spec.param_names
    lam, r_force = names.index("lambda"), names.index("r_force")
    x = np.array(spec.default, dtype=float)
    for value, ok in ((0.0, True), (1.0, True), (np.nextafter(1.0, 2.0), False), (np.nextafter(0.0, -1.0), False)):
        y = x.copy()
        y[lam] = value
        if ok:
            spec.check_params(y)
        else:
            with pytest.raises(ValueError, match=r"outside the controller's domain: \[0, lambda\]"):
                spec.check_params(y)
    y = x.copy()
    y[r_force] = 0.0
    with pytest.raises(ValueError, match=r"\[0, r_force\]=0 not in \(0, inf\)"):
        spec.check_params(y)
    y[r_force] = 5e-324  # the smallest float above the open end
    spec.check_params(y)
