"""Exact gradients through the closed loop, held to an independent oracle; the gradient tuners."""

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from tuners import make_tuner
from wmr_gym.controllers.registry import controller_spec
from wmr_gym.gradients.oracle import interior_points, relative_errors
from wmr_gym.objective import make_robust_objective

DIFFERENTIABLE = ("lqr_fopid", "kanayama_lqr", "integral_backstepping", "bsc_fopid", "pid_lqr")


def interior(obj, n: int, seed: int) -> np.ndarray:
    return interior_points(obj.bounds, n, seed)


def test_the_gradient_of_the_paper_controller_matches_the_oracle():
    obj = wmr_gym.make_objective("circle")
    x = interior(obj, 3, seed=0)
    cost, grad = obj.value_and_grad(x)
    np.testing.assert_array_equal(cost, obj(x))  # the value is the objective's own, bit for bit
    errs = relative_errors(obj, x, grad)
    assert np.median(errs) <= 1e-6 and errs.max() <= 1e-3, (np.median(errs), errs.max())


@pytest.mark.slow
@pytest.mark.parametrize("task", ["s_shape", "circle", "figure8"])
@pytest.mark.parametrize("controller", DIFFERENTIABLE)
def test_the_gradient_matches_the_oracle_on_50_interior_points(task, controller):
    obj = wmr_gym.make_objective(task, controller=controller)
    x = interior(obj, 50, seed=1)
    cost, grad = obj.value_and_grad(x)
    smooth = ~obj.evaluate(x).diverged
    errs = relative_errors(obj, x[smooth], grad[smooth])
    assert smooth.sum() >= 45
    assert np.median(errs) <= 1e-6 and errs.max() <= 1e-3, (np.median(errs), errs.max())


@pytest.mark.parametrize("controller", DIFFERENTIABLE)
def test_the_value_and_its_metrics_are_the_plain_rollouts_bit_for_bit(controller):
    """The value comes from the twins' real parts; it must be the plain loop's, on every plant and option
    that changes the loop's path: noise, actuator limits, a start offset, the physical plant, a divergence."""
    cases = [
        ("s_shape", {}),
        ("figure8", {"plant": {"pose_noise_sd": 0.01, "velocity_noise_sd": 0.02, "disturbance_torque": 0.3}}),
        ("circle", {"plant": {"torque_limit": 2.0, "force_limit": 5.0}, "initial_offset": [0.1, -0.1, 0.2]}),
        ("s_shape", {"plant": {"model": "physical"}}),
    ]
    for task, options in cases:
        obj = wmr_gym.make_objective(task, controller=controller, sim={"dt": 0.02}, **options)
        x = interior(obj, 4, seed=5)
        x[3] = obj.bounds[:, 1]  # a corner of the box: saturated, or diverged
        info = obj.grad_info(x)
        plain = obj.evaluate(x)
        for field in ("cost", "mse", "effort", "diverged", "diverge_time", "peak_torque", "peak_force", "peak_speed"):
            np.testing.assert_array_equal(getattr(info.result, field), getattr(plain, field), err_msg=f"{task} {field}")


def test_the_robust_objective_gives_the_gradient_of_its_mean_and_of_its_cvar():
    x = interior(wmr_gym.make_objective("circle"), 1, seed=2)
    for risk in ("mean", "cvar"):
        rob = make_robust_objective("circle", k=3, risk=risk, alpha=0.4, sim={"dt": 0.05})
        cost, grad = rob.value_and_grad(x)
        np.testing.assert_allclose(cost, rob(x), rtol=1e-12)
        errs = relative_errors(rob, x, grad)
        assert np.median(errs) <= 1e-6 and errs.max() <= 1e-3, (risk, np.median(errs), errs.max())


def test_a_diverged_run_has_a_zero_gradient_and_a_flag_never_nan():
    obj = wmr_gym.make_objective("s_shape")
    x = np.array(obj.problem.controller.default)[None].repeat(2, axis=0)
    x[1, 5:9] = 1e-3  # nearly no state weight, a huge R: the LQR loop barely acts
    x[1, 9:] = 1e6
    x[1, :3] = [50.0, 20.0, 20.0]
    info = obj.grad_info(x)
    assert info.diverged.tolist() == [False, True]
    assert np.all(np.isfinite(info.grad)) and np.any(info.grad[0] != 0.0)
    assert np.all(info.grad[info.diverged] == 0.0)


def test_value_and_grad_refuses_what_it_cannot_differentiate():
    assert not controller_spec("paper_gains").differentiable
    assert controller_spec("lqr_fopid").differentiable
    fixed = wmr_gym.make_objective("circle", controller="paper_gains")
    with pytest.raises(ValueError, match="differentiable controllers: lqr_fopid"):
        fixed.value_and_grad(np.array(fixed.problem.controller.default)[None])

    class Scaled(wmr_gym.Objective):
        def __call__(self, gains):
            return 2.0 * super().__call__(gains)

    scaled = Scaled(wmr_gym.make_problem("circle"))
    with pytest.raises(ValueError, match="redefines the cost"):
        scaled.value_and_grad(interior(scaled, 1, 0))
    obj = wmr_gym.make_objective("circle")
    bad = interior(obj, 1, 0)
    bad[0, 3] = 1.5  # lambda outside [0, 1]
    with pytest.raises(ValueError, match="domain") as plain:
        obj(bad)
    with pytest.raises(ValueError, match="domain") as grad:
        obj.value_and_grad(bad)
    assert str(plain.value) == str(grad.value)  # the same message as the plain objective


def test_the_env_returns_the_gradient_in_info_on_request():
    env = gym.make("WMRTrack-v0", task="circle", gradient=True)
    env.reset(seed=0)
    a = np.linspace(-0.5, 0.5, 11)
    _, reward, _, _, info = env.step(a)
    obj = wmr_gym.make_objective("circle")
    np.testing.assert_allclose(info["gradient"], obj.value_and_grad(info["gains"][None])[1][0], rtol=1e-12)
    h = 1e-5
    e = np.zeros(11)
    e[0] = h
    space = obj.space
    fd = (obj(space.from_action(a + e)[None])[0] - obj(space.from_action(a - e)[None])[0]) / (2 * h)
    assert info["action_gradient"][0] == pytest.approx(fd, rel=1e-5)
    assert reward == -info["cost"]
    with pytest.raises(ValueError, match="plain episodes"):
        gym.make("WMRTrack-v0", gradient=True, scenarios="robust")


@pytest.mark.parametrize("name", ["gradient", "difftune"])
def test_gradient_tuners_count_one_episode_per_value_and_gradient(name):
    obj = wmr_gym.make_objective("circle", sim={"dt": 0.05})
    result = make_tuner(name, seed=0).minimize(obj, obj.bounds, 30)
    assert result.evaluations == 30 and result.extra["gradient"] == "exact"
    assert result.best_cost == obj(result.best_x[None])[0]


def test_the_paper_problem_is_solved_by_l_bfgs_b_in_a_hundred_episodes():
    """The issue's finding: from the box's centre L-BFGS-B reaches the best cost any tuner found (2.5167e-4)."""
    obj = wmr_gym.make_objective("s_shape")
    result = make_tuner("gradient", seed=0).minimize(obj, obj.bounds, 100)
    assert result.best_cost <= 2.5167e-4 * 1.001


def test_a_gradient_tuner_without_gradients_takes_counted_finite_differences():
    def bowl(x):
        return ((x - 0.3) ** 2).sum(axis=1)

    result = make_tuner("gradient", seed=0).minimize(bowl, np.tile([-1.0, 1.0], (3, 1)), 60)
    assert result.evaluations <= 60 and result.extra["gradient"] == "finite differences"
    assert result.best_cost < 1e-10


def test_a_non_finite_gradient_stops_the_run_cleanly_with_its_best_point():
    class Poisoned:
        calls = 0

        def __call__(self, x):
            return ((x - 0.3) ** 2).sum(axis=1)

        def value_and_grad(self, x):
            Poisoned.calls += 1
            g = 2 * (x - 0.3)
            if Poisoned.calls == 4:
                g[:] = np.nan
            return self(x), g

    result = make_tuner("difftune", seed=0).minimize(Poisoned(), np.tile([-1.0, 1.0], (2, 1)), 50)
    assert "non-finite gradient" in result.extra["stopped"] and result.evaluations == 4
    assert np.isfinite(result.best_cost) and result.best_x is not None


def test_without_restarts_a_gradient_tuner_makes_one_descent_and_leaves_the_rest():
    def bowl(x):
        return ((x - 0.3) ** 2).sum(axis=1)

    one = make_tuner("gradient", seed=0, restarts=0).minimize(bowl, np.tile([-1.0, 1.0], (3, 1)), 500)
    many = make_tuner("gradient", seed=0).minimize(bowl, np.tile([-1.0, 1.0], (3, 1)), 500)
    assert one.extra["restarts"] == 0 and one.evaluations < 500
    assert many.evaluations == 500 and many.extra["restarts"] > 0
    with pytest.raises(ValueError, match="restarts"):
        make_tuner("difftune", restarts=-2)


def test_the_plant_sensitivity_matches_differences_of_the_plant_factors():
    from wmr_gym import PAPER_GAINS
    from wmr_gym.gradients.rollout import PLANT_FACTORS, plant_sensitivity

    obj = wmr_gym.make_objective("circle")
    g = np.asarray(PAPER_GAINS)[None]
    slope = plant_sensitivity(obj.problem, g)[0]
    for j, name in enumerate(PLANT_FACTORS):
        h = 1e-4
        up = wmr_gym.make_objective("circle", plant={name: 1 + h})(g)[0]
        down = wmr_gym.make_objective("circle", plant={name: 1 - h})(g)[0]
        assert slope[j] == pytest.approx((up - down) / (2 * h), rel=1e-6), name


@pytest.mark.parametrize("handling", ["feasibility", "penalty"])
def test_the_constrained_fitness_has_the_oracle_gradient_on_both_sides_of_the_limit(handling):
    limits = {"limits": {"peak_torque": 80.0}, "handling": handling}  # these points peak at 78.8-81.1 N m
    obj = wmr_gym.make_objective("circle", constraints=limits, sim={"dt": 0.05})
    x = interior(obj, 12, seed=3)
    judged = obj.assess(x)
    fitness, grad = obj.value_and_grad(x)
    np.testing.assert_array_equal(fitness, judged.fitness)
    clear = np.abs(judged.result.peak_torque / 80.0 - 1.0) > 0.002  # the stencil stays on one side
    assert judged.feasible[clear].any() and (~judged.feasible[clear]).any()
    # an infeasible run's fitness carries the ceiling (~2), whose rounding in the oracle (~1e-11) swamps the
    # entries that are truly 0 (the peak at the first sample does not depend on the kinematic gains)
    errs = relative_errors(obj, x[clear], grad[clear], floor=1e-3)
    assert np.median(errs) <= 1e-6 and errs.max() <= 1e-3, (np.median(errs), errs.max())


def test_a_log_scaled_view_passes_the_gradient_through_the_chain_rule():
    from wmr_gym.search_space import search_view

    names = wmr_gym.make_objective("circle").param_names
    obj = wmr_gym.make_objective("circle", log_scale=names[5:], sim={"dt": 0.05})
    view = search_view(obj)
    u = np.random.default_rng(4).uniform(0.2, 0.8, (2, len(names)))
    cost, grad = view.target.value_and_grad(u)
    np.testing.assert_array_equal(cost, view.target(u))
    errs = relative_errors(view.target, u, grad)
    assert np.median(errs) <= 1e-6 and errs.max() <= 1e-3
