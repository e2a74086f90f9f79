"""The deployed trackers, Regulated Pure Pursuit (Nav2) and Stanley, against closed forms no one here wrote."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmr_gym
from wmr_gym.controllers.pursuit import RegulatedPurePursuit, lookahead_point
from wmr_gym.controllers.stanley import StanleyKinematics


def _ref(v: float, w: float, n: int = 1) -> np.ndarray:
    return np.tile([0.0, 0.0, 0.0, v, w], (n, 1))


def test_pure_pursuit_steers_onto_coulters_arc():
    """Coulter 1992: the arc through the goal point (x_l, y_l) has curvature 2 y_l / (x_l^2 + y_l^2)."""
    d, v, t_l = 0.2, 0.4, 1.5  # a straight reference 0.2 m to the left; lookahead v t_L = 0.6 m
    law = RegulatedPurePursuit([[t_l, 0.1, 2.0, 1e-6, 0.0]])
    cmd = law(np.array([[0.0, d, 0.0]]), _ref(v, 0.0))
    x_l = v * t_l
    assert cmd[0, 0] == pytest.approx(v)
    assert cmd[0, 1] / cmd[0, 0] == pytest.approx(2 * d / (x_l**2 + d**2), rel=1e-12)


def test_pure_pursuit_on_its_own_circle_commands_the_circle():
    """A point on a circle of radius R seen from another point of it, tangent: 2 y / (x^2 + y^2) = 1 / R."""
    radius, v = 0.5, 0.3
    for lookahead in (0.1, 0.4, 0.9):
        law = RegulatedPurePursuit([[lookahead / v, 0.05, 3.0, 1e-6, 0.0]])
        cmd = law(np.zeros((1, 3)), _ref(v, v / radius))
        assert cmd[0, 1] / cmd[0, 0] == pytest.approx(1.0 / radius, rel=1e-9)


def test_the_lookahead_scales_with_speed_within_its_limits():
    for v, expected in ((0.1, 0.3), (0.4, 0.6), (2.0, 0.9)):  # clamp(v 1.5 s, 0.3 m, 0.9 m): Nav2's defaults
        x_l, y_l = lookahead_point(np.zeros((1, 3)), _ref(v, 0.0), np.clip(v * 1.5, 0.3, 0.9))
        assert (x_l[0], y_l[0]) == pytest.approx((expected, 0.0))


def test_curvature_regulation_slows_on_tight_arcs():
    """Nav2: below regulated_linear_scaling_min_radius the speed is scaled by r / r_min."""
    v, r_min = 0.4, 0.9
    law = RegulatedPurePursuit([[1.5, 0.1, 2.0, r_min, 0.0]])
    err = np.array([[0.0, 0.3, 0.0]])  # goal point (0.6, 0.3): kappa = 0.6 / 0.45, r = 0.75 m < 0.9 m
    cmd = law(err, _ref(v, 0.0))
    radius = (0.6**2 + 0.3**2) / (2 * 0.3)
    assert cmd[0, 0] == pytest.approx(v * radius / r_min)
    assert cmd[0, 1] == pytest.approx(cmd[0, 0] / radius)


def test_stanley_is_thruns_law_as_a_heading_target():
    """Thrun et al. 2006, eq. 1: delta = psi + atan(k e / (k_soft + v)); here omega = omega_d + k_h delta."""
    k, k_soft, k_h, v, w, e2, e3 = 0.5, 1.0, 2.0, 0.3, 0.1, 0.05, -0.02
    cmd = StanleyKinematics([[k, k_soft, k_h, 0.0]])(np.array([[0.0, e2, e3]]), _ref(v, w))
    assert cmd[0, 1] == pytest.approx(w + k_h * (e3 + math.atan(k * e2 / (k_soft + v))), rel=1e-14)
    assert cmd[0, 0] == pytest.approx(v * math.cos(e3), rel=1e-14)


@pytest.mark.parametrize("name", ["rpp", "stanley"])
def test_the_compiled_trackers_equal_their_numpy_laws(name):
    spec = wmr_gym.controller_spec(name)
    b = np.array(spec.bounds)
    x = b[:, 0] + np.random.default_rng(0).random((4, b.shape[0])) * (b[:, 1] - b[:, 0])
    fast = wmr_gym.make_objective("figure8", controller=name, sim={"dt": 0.05}).evaluate(x)
    slow = wmr_gym.make_objective("figure8", controller=name, sim={"dt": 0.05}, backend="numpy").evaluate(x)
    np.testing.assert_array_equal(fast.diverged, slow.diverged)
    np.testing.assert_allclose(fast.cost, slow.cost, rtol=1e-9)


ROBOT = {"mass": 12.0, "inertia": 0.4, "wheel_radius": 0.08, "track_width": 0.4}


def test_stanley_tracks_at_its_defaults_on_the_physical_plant():
    objective = wmr_gym.make_objective("circle", controller="stanley", plant="physical", robot=ROBOT)
    result = objective.evaluate(np.asarray(objective.problem.controller.default)[None])
    assert not result.diverged[0] and result.rms_position_error[0] < 0.005


def test_rpps_curvature_regulation_lags_a_timed_circle_by_the_hand_derived_distance():
    """On the 0.5 m circle at 0.15 m/s, Nav2's regulation (r_min 0.9 m) scales the speed by R / r_min, so the
    along-track gain must hold a lag e1 with (v + k e1) R / r_min = v: e1 = v (r_min / R - 1) / k = 0.12 m.
    With r_min below the circle's radius there is no regulation and no lag."""
    objective = wmr_gym.make_objective("circle", controller="rpp", plant="physical", robot=ROBOT)
    x = np.asarray(objective.problem.controller.default)[None].copy()
    result = objective.evaluate(x, record=True)
    lag = result.traces.errors[0, -50:]  # the last second: the steady state
    assert np.hypot(lag[:, 0], lag[:, 1]).mean() == pytest.approx(0.15 * (0.9 / 0.5 - 1) / 1.0, rel=0.05)
    x[0, 3] = 0.4  # min_radius under the circle's 0.5 m
    assert objective.evaluate(x).rms_position_error[0] < 0.01


def test_a_negative_lookahead_is_refused_by_the_spec():
    objective = wmr_gym.make_objective("circle", controller="rpp")
    x = np.asarray(objective.problem.controller.default)[None].copy()
    x[0, 0] = -1.0
    with pytest.raises(ValueError, match="lookahead_time"):
        objective(x)


@pytest.mark.parametrize("plant", ["paper", "physical", "mujoco"])
def test_every_deployed_tracker_runs_on_every_plant(plant):
    """RPP, Stanley and (a light) MPPI at their defaults on eq. 22, the physical plant and MuJoCo (the numpy
    loop): none diverges; Stanley and MPPI track the circle within a centimetre, RPP lags it by its curvature
    regulation's 12 cm (the hand-derived case above)."""
    if plant == "mujoco":
        pytest.importorskip("mujoco")
    light_mppi = wmr_gym.mppi_spec(wmr_gym.MPPISettings(samples=100, horizon=30))
    for controller, worst in (("rpp", 0.13), ("stanley", 0.01), (light_mppi, 0.01)):
        objective = wmr_gym.make_objective("circle", controller=controller, plant=plant, robot=ROBOT)
        result = objective.evaluate(np.asarray(objective.problem.controller.default)[None])
        assert not result.diverged[0] and result.rms_position_error[0] < worst, (controller, plant)
