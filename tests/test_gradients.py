"""Exact gradients through the closed loop, held to an independent oracle; the gradient tuners."""

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from tuners import make_tuner
from wmr_gym.controllers.registry import controller_spec
from wmr_gym.objective import make_robust_objective

DIFFERENTIABLE = ("lqr_fopid", "kanayama_lqr", "integral_backstepping", "bsc_fopid", "pid_lqr")


def oracle(f, x: np.ndarray, rel: float = 1e-4) -> np.ndarray:
    """Fourth-order central differences of the plain cost, step ``rel * max(1, |x_j|)``.

    The step balances the stencil's truncation error (O(h^4) times the fifth derivative) against rounding
    (~1e-16 * cost / h): at 1e-4 both stay near 1e-9 relative for these costs, where a second-order
    stencil at 1e-6 leaves ~1e-6 (tried: median 1e-7 against 2e-9).
    """
    d = x.size
    out = np.empty(d)
    for j in range(d):
        h = rel * max(1.0, abs(x[j]))
        e = np.zeros(d)
        e[j] = h
        pts = np.stack([x + 2 * e, x + e, x - e, x - 2 * e])
        c = f(pts)
        out[j] = (-c[0] + 8 * c[1] - 8 * c[2] + c[3]) / (12 * h)
    return out


def interior(obj, n: int, seed: int) -> np.ndarray:
    lo, hi = obj.bounds[:, 0], obj.bounds[:, 1]
    return lo + (0.2 + 0.6 * np.random.default_rng(seed).random((n, obj.dim))) * (hi - lo)


def relative_errors(obj, x: np.ndarray, grad: np.ndarray) -> np.ndarray:
    errs = []
    for i in range(x.shape[0]):
        ref = oracle(obj, x[i])
        errs.extend(np.abs(ref - grad[i]) / np.maximum(np.abs(ref), 1e-300))
    return np.array(errs)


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
    limited = wmr_gym.make_objective("circle", constraints={"peak_torque": 10.0})
    with pytest.raises(ValueError, match="constrained"):
        limited.value_and_grad(interior(limited, 1, 0))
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
