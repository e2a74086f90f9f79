"""The nonlinear MPC on the simulator's own plant: its two models, its solve against an independent one, its loop."""

import subprocess
import sys

import numpy as np
import pytest

import wmr_gym
from wmr_gym.config import RobotParams
from wmr_gym.controllers.registry import controller_spec
from wmr_gym.model import dynamics_matrices
from wmr_gym.plants.paper import Eq22Step
from wmr_gym.simulator import reference_samples, sample_times, simulate
from wmr_gym.tasks.trajectories import make_task

casadi = pytest.importorskip("casadi")
from wmr_gym.config import PlantOptions  # noqa: E402
from wmr_gym.controllers.nmpc import (  # noqa: E402
    NMPC_DEFAULT,
    NMPCController,
    NMPCProblem,
    NMPCSettings,
    no_slip_step_function,
    plant_step_function,
    settings_for_plant,
)
from wmr_gym.plants.physical import NoSlipStep, PhysicalParams  # noqa: E402

DT, N = 0.02, 10


def test_the_prediction_model_is_the_simulators_step():
    a, b = dynamics_matrices(RobotParams())
    plant = Eq22Step(np.diag(a), b, DT)
    f = plant_step_function(RobotParams(), DT)
    rng = np.random.default_rng(0)
    for _ in range(5):
        pose, x, u = rng.normal(size=(1, 3)), rng.normal(size=(1, 4)), rng.normal(size=(1, 4)) * 20
        new_pose, new_x = plant(pose, x, u)
        got = np.asarray(f(np.r_[pose[0], x[0]], u[0])).ravel()
        np.testing.assert_allclose(got, np.r_[new_pose[0], new_x[0]], rtol=1e-13, atol=1e-15)
    straight = np.asarray(f(np.r_[0.0, 0.0, 0.3, 0.2, 0.0, 4.0, 4.0], np.zeros(4))).ravel()  # dtheta = 0: no 0/0
    assert np.all(np.isfinite(straight)) and straight[0] == pytest.approx(0.2 * DT * np.cos(0.3))


def _single_shooting_first_move(step, pose0, x0, ref, w, bound, commands=(0, 1, 2, 3)):
    """The same OCP by scipy's SLSQP over the inputs alone, the plant rolled out by its own PlantStep: an
    independent solve. ``commands`` are the inputs' places in (F_L, F_R, tau_L, tau_R), the others 0;
    ``bound`` is their box (len(commands),)."""
    from scipy.optimize import minimize

    m = len(commands)
    prices = np.array([w[3], w[3], w[4], w[4]])[list(commands)]

    def cost(flat):
        u = np.zeros((N, 4))
        u[:, list(commands)] = flat.reshape(N, m) * bound
        pose, x, c = pose0[None].copy(), x0[None].copy(), 0.0
        for k in range(N):
            pose, x = step(pose, x, u[k][None])
            c += float(prices @ u[k, list(commands)] ** 2)
            e = pose[0] - ref[k + 1, :3]
            c += (w[5] if k + 1 == N else 1.0) * (w[0] * (e[0] ** 2 + e[1] ** 2) + w[1] * e[2] ** 2)
            c += w[2] * ((x[0, 0] - ref[k + 1, 3]) ** 2 + (x[0, 1] - ref[k + 1, 4]) ** 2)
        return c

    res = minimize(cost, np.zeros(m * N), method="SLSQP", bounds=[(-1, 1)] * (m * N),
                   options={"maxiter": 500, "ftol": 1e-14})  # fmt: skip
    assert res.success, res.message
    return res.x.reshape(N, m)[0] * bound


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["sqp_qrqp", "ipopt"])
def test_the_first_move_matches_an_independent_solve_on_sampled_states(solver):
    settings = NMPCSettings(horizon=N, solver=solver, torque_limit=20.0, force_limit=30.0)
    problem = NMPCProblem(RobotParams(), DT, settings)
    task = make_task("circle")
    refs = np.asarray(reference_samples(task, DT, sample_times(task.duration, DT).size))
    w, rng = np.array(NMPC_DEFAULT), np.random.default_rng(0)
    for _ in range(3):
        k0 = int(rng.integers(0, 900))
        ref = refs[k0 : k0 + N + 1].copy()
        ref[:, 2] = np.unwrap(ref[:, 2])
        s0 = np.r_[ref[0, :3] + rng.normal(0, 0.02, 3), ref[0, 3], ref[0, 4], 0.0, 0.0]
        s0[5:] = [(s0[3] - 0.135 * s0[4]) / 0.05, (s0[3] + 0.135 * s0[4]) / 0.05]
        u, _, ok, _ = problem.solve(s0, ref, w, np.concatenate([np.tile(s0, N + 1), np.zeros(4 * N)]))
        assert ok
        a, b = dynamics_matrices(RobotParams())
        independent = _single_shooting_first_move(Eq22Step(np.diag(a), b, DT), s0[:3], s0[3:], ref, w,
                                                  settings.input_bounds())  # fmt: skip
        np.testing.assert_allclose(u, independent, rtol=0, atol=1e-4 * np.abs(independent).max())


def test_nmpc_tracks_a_short_task_better_than_the_papers_gains_within_its_limits(short_task):
    task = short_task
    ctrl = NMPCController(np.array(NMPC_DEFAULT)[None], settings=NMPCSettings(horizon=N, torque_limit=20.0))
    result = simulate(ctrl, task, backend="numpy")
    paper = simulate(wmr_gym.controllers.HybridController.from_gains(np.asarray(wmr_gym.PAPER_GAINS)[None]), task)
    assert result.cost[0] < paper.cost[0] and not result.diverged[0]
    assert result.peak_torque[0] <= 20.0 + 1e-6  # a hard constraint of every solve
    stats = ctrl.stats[0].summary()
    assert stats["solves"] == sample_times(task.duration, DT).size and stats["failures"] == 0
    assert 0 < stats["ms_mean"] <= stats["ms_p95"] <= stats["ms_max"]


def test_nmpc_is_a_registered_numpy_only_controller_and_refuses_bad_settings():
    spec = controller_spec("nmpc")
    assert not spec.compiled and not spec.differentiable and spec.tunable
    with pytest.raises(ValueError, match="no compiled form"):
        wmr_gym.make_objective("circle", controller="nmpc", backend="compiled")(np.array(spec.default)[None])
    with pytest.raises(ValueError, match="horizon must be an integer >= 1"):
        NMPCSettings(horizon=0)
    with pytest.raises(ValueError, match="unknown NMPC solver"):
        NMPCSettings(solver="acados")
    with pytest.raises(ValueError, match="torque_limit"):
        NMPCSettings(torque_limit=-1.0)
    with pytest.raises(ValueError, match="domain"):
        wmr_gym.make_objective("circle", controller="nmpc")(-np.ones((1, 6)))


def test_without_casadi_the_nmpc_names_the_extra():
    code = (
        "import sys; sys.modules['casadi'] = None\n"
        "import numpy as np, wmr_gym\n"
        "from wmr_gym.controllers.registry import controller_spec\n"
        "assert not controller_spec('nmpc').compiled\n"
        "try:\n"
        "    wmr_gym.make_objective('circle', controller='nmpc')(np.array(controller_spec('nmpc').default)[None])\n"
        "except ImportError as exc:\n"
        "    print(exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "pip install -e '.[mpc]'" in out.stdout


def test_a_failed_solve_applies_the_previous_plan_and_is_counted(short_task):
    task = short_task
    ctrl = NMPCController(np.array(NMPC_DEFAULT)[None], settings=NMPCSettings(horizon=N, max_iter=1, solver="ipopt"))
    result = simulate(ctrl, task, backend="numpy")
    stats = ctrl.stats[0].summary()
    assert stats["failures"] > 0 and np.isfinite(result.cost[0])


@pytest.mark.slow
@pytest.mark.parametrize("task", ["s_shape", "circle", "figure8"])
def test_nmpc_tracks_every_task_better_than_the_papers_published_gains(task):
    """Started on the reference, no limits (the issue's check); the README's table has the ratios."""
    ctrl = NMPCController(np.array(NMPC_DEFAULT)[None])
    result = simulate(ctrl, make_task(task), backend="numpy")
    paper = wmr_gym.make_objective(task)(np.asarray(wmr_gym.PAPER_GAINS)[None])[0]
    assert result.cost[0] < paper / 100 and ctrl.stats[0].failures == 0


def test_the_env_carries_the_nmpc_solve_statistics_in_info(short_task):
    import gymnasium as gym

    env = gym.make("WMRTrack-v0", task=short_task, controller="nmpc")
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(6))
    solver = info["solver"]
    assert solver["solves"] == sample_times(short_task.duration, DT).size and solver["failures"] == 0
    assert 0 < solver["ms_mean"] <= solver["ms_p95"] <= solver["ms_max"] and solver["iterations_mean"] >= 1
    assert (
        np.isfinite(reward) and "solver" not in gym.make("WMRTrack-v0", task=short_task).unwrapped.step(np.zeros(11))[4]
    )


# --- the no-slip model: the NMPC on the physical plant ------------------------------------------------------------

#: A robot unlike the paper's (the "which controller" table's), and its wheels.
OTHER = RobotParams(mass=12.0, inertia=0.4, wheel_radius=0.08, track_width=0.4)
WHEELS = PhysicalParams(wheel_inertia=0.002)


def test_the_no_slip_model_is_the_physical_plants_step():
    plant = NoSlipStep([OTHER], WHEELS, DT)
    f = no_slip_step_function(OTHER, WHEELS, DT)
    rng = np.random.default_rng(1)
    for _ in range(5):
        pose, x = rng.normal(size=(1, 3)), rng.normal(size=(1, 4))
        u = np.r_[rng.normal(size=2) * 50, rng.normal(size=2) * 5][None]  # the body forces are dropped
        new_pose, new_x = plant(pose, x, u)
        got = np.asarray(f(np.r_[pose[0], x[0, :2]], u[0, 2:])).ravel()
        np.testing.assert_allclose(got, np.r_[new_pose[0], new_x[0, :2]], rtol=1e-13, atol=1e-15)


def test_the_registry_nmpc_takes_the_problems_plant_model_and_motor_limits():
    assert settings_for_plant(None) == NMPCSettings()
    paper = settings_for_plant(PlantOptions(torque_limit=7.0, force_limit=9.0))
    assert (paper.model, paper.torque_limit, paper.force_limit) == ("paper", 7.0, 9.0)
    physical = settings_for_plant(
        PlantOptions(model="physical", model_params={"wheel_inertia": 0.002}, torque_limit=5.0)
    )
    assert (physical.model, physical.model_params, physical.torque_limit) == ("no_slip", WHEELS, 5.0)
    assert settings_for_plant(PlantOptions(model="physical")).model_params is None  # the model's default
    assert settings_for_plant(PlantOptions(model="mujoco")).model == "no_slip"  # its motors carry the torques only
    assert settings_for_plant(PlantOptions(), horizon=4).horizon == 4
    problem = wmr_gym.make_problem(
        "circle",
        controller="nmpc",
        plant={"model": "physical", "model_params": {"wheel_inertia": 0.002}, "torque_limit": 5.0},
    )
    built = problem.build(np.array(NMPC_DEFAULT)[None])
    assert built.settings == NMPCSettings(torque_limit=5.0, model="no_slip", model_params=WHEELS)
    with pytest.raises(ValueError, match="unknown NMPC prediction model 'kinematic'"):
        NMPCSettings(model="kinematic")
    with pytest.raises(ValueError, match="model_params must be None or PhysicalParams"):
        NMPCSettings(model="no_slip", model_params={"wheel_inertia": 0.1})


@pytest.mark.slow
def test_the_no_slip_first_move_matches_an_independent_solve_on_sampled_states():
    settings = NMPCSettings(horizon=N, torque_limit=2.0, model="no_slip", model_params=WHEELS)
    problem = NMPCProblem(OTHER, DT, settings)
    task = make_task("circle")
    refs = np.asarray(reference_samples(task, DT, sample_times(task.duration, DT).size))
    w, rng = np.array(NMPC_DEFAULT), np.random.default_rng(2)
    for _ in range(3):
        k0 = int(rng.integers(0, 900))
        ref = refs[k0 : k0 + N + 1].copy()
        ref[:, 2] = np.unwrap(ref[:, 2])
        s0 = np.r_[ref[0, :3] + rng.normal(0, 0.02, 3), ref[0, 3], ref[0, 4]]
        u, _, ok, _ = problem.solve(s0, ref, w, problem.start(s0))
        assert ok and u[0] == u[1] == 0.0  # no body force is commanded
        step, x0 = NoSlipStep([OTHER], WHEELS, DT), np.r_[s0[3:], 0.0, 0.0]  # the wheel speeds follow the body
        independent = _single_shooting_first_move(step, s0[:3], x0, ref, w, np.full(2, 2.0), commands=(2, 3))
        np.testing.assert_allclose(u[2:], independent, rtol=0, atol=1e-4 * np.abs(independent).max())


def test_on_the_physical_plant_the_no_slip_nmpc_tracks_and_the_eq22_one_does_not_move(short_task):
    """The failure the no-slip model fixes: eq. 22's NMPC puts its effort into body forces the motors drop."""
    plant = {"model": "physical", "model_params": {"wheel_inertia": 0.002}, "torque_limit": 5.0}
    problem = wmr_gym.make_problem(short_task, controller="nmpc", robot=OTHER, plant=plant)
    weights = np.array(NMPC_DEFAULT)[None]
    ours = problem.build(weights)
    result = problem.run(ours)
    eq22 = NMPCController(weights, OTHER, settings=NMPCSettings(torque_limit=5.0, max_iter=5))
    stuck = problem.run(eq22)
    paper = problem.run(wmr_gym.make_problem(short_task, robot=OTHER, plant=plant).build(
        np.asarray(wmr_gym.PAPER_GAINS)[None]))  # fmt: skip
    assert ours.stats[0].failures == 0 and not result.diverged[0] and result.peak_torque[0] <= 5.0 + 1e-9
    assert result.cost[0] < paper.cost[0] / 10
    assert stuck.rms_position_error[0] > 100 * result.rms_position_error[0]


def test_the_no_slip_nmpc_holds_on_mujoco(short_task):
    """MuJoCo's wheels roll on a floor with friction, no model of ours: the no-slip prediction still tracks."""
    pytest.importorskip("mujoco")
    plant = {"model": "mujoco", "torque_limit": 5.0}
    problem = wmr_gym.make_problem(short_task, controller="nmpc", robot=OTHER, plant=plant)
    ctrl = problem.build(np.array(NMPC_DEFAULT)[None])
    assert ctrl.settings.model == "no_slip"
    result = problem.run(ctrl)
    paper = problem.run(wmr_gym.make_problem(short_task, robot=OTHER, plant=plant).build(
        np.asarray(wmr_gym.PAPER_GAINS)[None]))  # fmt: skip
    assert not result.diverged[0] and result.peak_torque[0] <= 5.0 + 1e-9 and ctrl.stats[0].failures == 0
    assert result.cost[0] < paper.cost[0] / 10
