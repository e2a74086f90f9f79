"""MPPI (Nav2's sampling MPC): a hand-derived closed form of its update, its two implementations, its settings."""

from __future__ import annotations

import numpy as np
import pytest

import wmr_gym
from wmr_gym.controllers.catalog import mppi_spec
from wmr_gym.controllers.mppi import MPPIKinematics, MPPISettings, mppi_step, mppi_step_parallel, standard_normals

WIDE = {"vx_min": -100.0, "vx_max": 100.0, "wz_max": 100.0, "ax_max": 1e9, "az_max": 1e9}


def _one_step_law(params, samples, a, b, target, dt):
    """A law whose reference starts at the origin with speeds (a, b); after one model step it is at ``target``."""
    law = MPPIKinematics([params], MPPISettings(samples=samples, horizon=1, stride=1, **WIDE))
    law.preview(np.array([[0.0, 0.0, 0.0, a, b], [*target, a, b]]))
    law.reset(dt=dt, horizon=2 * dt, n_runs=1)
    return law


def test_the_update_is_the_gaussian_tilt_of_its_sampling_by_the_cost():
    """Hand-derived: with one model step from the reference's start, the rollout is x = v dt, theta = w dt, so
    S = w_p (v dt - x_r)^2 + w_h (w dt - theta_r)^2 + gamma (a e_v / s_v^2 + b e_w / s_w^2), quadratic in v and
    w. The exp(-S / temperature)-weighted mean of v ~ N(a, s_v^2) is then the mean of a Gaussian of precision
    1 / s_v^2 + 2 w_p dt^2 / temperature and linear term a / s_v^2 + 2 w_p dt x_r / temperature
    - gamma a / (s_v^2 temperature); MPPI's update converges to it as the samples grow (likewise for w)."""
    temperature, gamma, sv, sw, wp, wh = 0.5, 0.01, 0.2, 0.4, 2e4, 40.0
    dt, a, b = 0.02, 0.3, 0.1
    target = (a * dt + 0.004, 0.0, b * dt - 0.01)
    law = _one_step_law((temperature, gamma, sv, sw, wp, wh), 400_000, a, b, target, dt)
    cmd = law(np.zeros((1, 3)), np.array([0.0, 0.0, 0.0, a, b]))[0]

    def tilt(prior, sd, weight, aim):
        precision = 1 / sd**2 + 2 * weight * dt**2 / temperature
        linear = prior / sd**2 + 2 * weight * dt * aim / temperature - gamma * prior / (sd**2 * temperature)
        return linear / precision, precision**-0.5

    (mv, sdv), (mw, sdw) = tilt(a, sv, wp, target[0]), tilt(b, sw, wh, target[2])
    assert abs(mv - a) > 50 * sdv / 400_000**0.5  # the cost moves the plan by far more than the tolerance
    assert cmd[0] == pytest.approx(mv, abs=6 * sdv / 400_000**0.5)
    assert cmd[1] == pytest.approx(mw, abs=6 * sdw / 400_000**0.5)


def test_a_cold_temperature_picks_the_best_sample():
    """temperature -> 0: the weights become the indicator of the cheapest sample, whose first move is applied."""
    dt, a, b, target = 0.02, 0.3, 0.0, (0.3 * 0.02 + 0.003, 0.0, 0.0)
    law = _one_step_law((1e-9, 0.0, 0.2, 0.2, 1e4, 0.0), 64, a, b, target, dt)
    cmd = law(np.zeros((1, 3)), np.array([0.0, 0.0, 0.0, a, b]))[0]
    v = a + 0.2 * standard_normals(0, 0, 64, 1)[:, 0, 0]
    assert cmd[0] == v[np.argmin((v * dt - target[0]) ** 2)]


def test_the_noise_is_standard_normal_and_seeded():
    z = standard_normals(3, 17, 20_000, 4)
    assert abs(z.mean()) < 0.02 and z.std() == pytest.approx(1.0, abs=0.02)
    assert abs(np.corrcoef(z[:, 0, 0], z[:, 0, 1])[0, 1]) < 0.03
    np.testing.assert_array_equal(z, standard_normals(3, 17, 20_000, 4))
    assert not np.array_equal(z, standard_normals(4, 17, 20_000, 4))
    assert not np.array_equal(z, standard_normals(3, 18, 20_000, 4))


def _packed(seed=0):
    rng = np.random.default_rng(seed)
    law = MPPIKinematics([[0.3, 0.015, 0.2, 0.4, 50.0, 2.0]], MPPISettings(samples=300, horizon=20))
    t = np.arange(200) * 0.02
    law.preview(np.stack([0.2 * t, 0.1 * np.sin(t), 0.1 * np.cos(t), np.full_like(t, 0.2), -0.1 * np.sin(t)], 1))
    law.reset(dt=0.02, horizon=4.0, n_runs=1)
    return law, rng


@pytest.mark.parametrize("step", [mppi_step, mppi_step_parallel], ids=["serial", "parallel"])
def test_the_compiled_step_equals_the_numpy_law(step):
    law, rng = _packed()
    packed = law.kernel(dt=0.02, horizon=4.0, n_runs=1)
    state = packed.state[0].copy()
    for k in range(5):
        err, ref = rng.normal(0, 0.05, 3), np.array([0.2 * k * 0.02, 0.0, 0.0, 0.2, 0.0])
        expected = law(err[None], ref)[0]
        out = np.empty(2)
        if step is mppi_step:
            step(packed.params[0], state, err, ref, out)
        else:
            step(packed.params[0], state, err, ref, out, 2)
        np.testing.assert_array_equal(out, expected)  # the same draws, order of sums and libm: the same bits


def test_the_compiled_step_is_the_numpy_laws_to_the_bit_at_random_points_of_the_whole_box():
    """Fed the same measurements (a closed loop's, recorded), the two give the same command at every step,
    anywhere in the box: the same noise, rollouts, libm exp and log, and order of the samples' sums."""
    from wmr_gym.tracking_errors import robot_frame_errors

    settings = MPPISettings(samples=64, horizon=12)
    spec = mppi_spec(settings)
    box = np.asarray(spec.bounds)
    points = np.random.default_rng(7).uniform(box[:, 0], box[:, 1], (8, box.shape[0]))
    task = wmr_gym.PathTask([[0, 0], [0.6, 0], [1.0, 0.4]], speed=0.3)
    problem = wmr_gym.make_problem(task, controller=spec, plant={"model": "physical", "torque_limit": 5.0})
    runs = problem.evaluate(points, record=True)
    refs, dt = runs.traces.reference, problem.sim.dt
    for i, x in enumerate(points):
        law = MPPIKinematics(x[None, :6], settings)
        law.preview(refs)
        law.reset(dt=dt, horizon=refs.shape[0] * dt, n_runs=1)
        packed = law.kernel(dt=dt, horizon=refs.shape[0] * dt, n_runs=1)
        state = packed.state[0].copy()
        for k in range(refs.shape[0]):
            err = robot_frame_errors(runs.traces.errors[i, k][None], runs.traces.pose[i, k, 2:3])[0]
            expected = law(err[None], refs[k])[0]
            out = np.empty(2)
            mppi_step(packed.params[0], state, err, refs[k], out)
            assert np.array_equal(out, expected), (i, k, out - expected)


def test_the_compiled_loop_equals_the_numpy_loop_at_the_defaults():
    spec = mppi_spec(MPPISettings(samples=64, horizon=12))
    x = np.array([spec.default, np.array(spec.default) * 1.2])
    fast = wmr_gym.make_objective("s_shape", controller=spec, sim={"dt": 0.05}).evaluate(x)
    slow = wmr_gym.make_objective("s_shape", controller=spec, sim={"dt": 0.05}, backend="numpy").evaluate(x)
    np.testing.assert_allclose(fast.cost, slow.cost, rtol=1e-9)


def test_a_run_is_reproducible_from_the_settings_seed():
    runs = [wmr_gym.make_objective("circle", controller=mppi_spec(MPPISettings(samples=32, horizon=10, seed=s)),
                                   sim={"dt": 0.05}) for s in (0, 0, 1)]  # fmt: skip
    costs = [r.evaluate(np.array(r.problem.controller.default)[None]).cost[0] for r in runs]
    assert costs[0] == costs[1] != costs[2]


@pytest.mark.slow
def test_the_registered_mppi_tracks_the_s_shape_at_nav2s_settings():
    objective = wmr_gym.make_objective("s_shape", controller="mppi")
    result = objective.evaluate(np.asarray(objective.problem.controller.default)[None])
    assert not result.diverged[0] and result.rms_position_error[0] < 0.01


@pytest.mark.parametrize(
    ("settings", "message"),
    [({"samples": 0}, "samples"), ({"horizon": 0}, "horizon"), ({"stride": 1.5}, "stride"),
     ({"vx_min": 1.0}, "vx_min"), ({"wz_max": -1.0}, "wz_max"), ({"seed": -1}, "seed")],
)  # fmt: skip
def test_bad_settings_are_refused(settings, message):
    with pytest.raises(ValueError, match=message):
        MPPISettings(**settings)


def test_a_nonpositive_temperature_is_refused_by_the_spec():
    objective = wmr_gym.make_objective("circle", controller="mppi")
    x = np.asarray(objective.problem.controller.default)[None].copy()
    x[0, 0] = 0.0
    with pytest.raises(ValueError, match="temperature"):
        objective(x)


def test_the_law_needs_the_reference_ahead():
    law = MPPIKinematics([[0.3, 0.015, 0.2, 0.4, 50.0, 2.0]])
    with pytest.raises(RuntimeError, match="preview"):
        law.kernel(dt=0.02, horizon=1.0, n_runs=1)


def test_the_per_step_compute_times_mppis_compiled_kernel():
    from wmr_gym.bench import per_step_compute

    spec = mppi_spec(MPPISettings(samples=50, horizon=8))
    problem = wmr_gym.make_problem("circle", controller=spec, sim={"dt": 0.1})
    row = per_step_compute(problem, np.asarray(spec.default))
    assert row["timed"] == "compiled, 1 thread"
    assert 0 < row["step_us_p50"] <= row["step_us_p95"] <= row["step_us_p99"]


def test_mppi_has_no_exact_gradient_and_auto_tunes_it_without_one():
    from tuners import make_tuner

    spec = mppi_spec(MPPISettings(samples=16, horizon=5))
    objective = wmr_gym.make_objective("circle", controller=spec, sim={"dt": 0.1})
    assert not spec.differentiable and not objective.gradient_available
    with pytest.raises(ValueError, match="no exact gradient"):
        objective.value_and_grad(np.asarray(spec.default)[None])
    result = make_tuner("auto", seed=0).minimize(objective, objective.bounds, 300)
    assert result.extra["delegate"] == "pso" and np.isfinite(result.best_cost)
