"""The plant models (wmr_gym.plants): the registry, the no-slip plant against its ODE, MuJoCo against it."""

import importlib.util

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import wmr_gym
from wmr_gym import PAPER_GAINS, make_objective, make_problem
from wmr_gym.config import PlantOptions, RobotParams
from wmr_gym.objective import make_robust_objective
from wmr_gym.plants import PhysicalParams, plant_step
from wmr_gym.plants.physical import body_matrices

DT = 0.02


def test_registered_plants_and_their_names():
    assert wmr_gym.available_plants()[:3] == ("paper", "physical", "mujoco")
    assert wmr_gym.plant_spec("physical").inputs == ("tau_L", "tau_R")
    assert wmr_gym.plant_spec("physical").state == ("X", "Y", "theta", "V", "omega")
    assert PlantOptions() == PlantOptions(model="paper")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"model": "segway"}, "unknown plant 'segway'"),
        ({"model": "physical", "model_params": {"wheel_mass": 1.0}}, "no field"),
        ({"model": "paper", "model_params": {"x": 1}}, "no parameters of its own"),
        ({"model": "physical", "model_params": {"wheel_inertia": -1.0}}, "wheel_inertia"),
        ({"model": "physical", "model_params": 3}, "must be a PhysicalParams"),
    ],
)
def test_bad_plant_options_are_refused_with_a_message(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PlantOptions(**kwargs)


def test_a_plant_whose_inputs_no_controller_commands_is_refused():
    from wmr_gym.plants.paper import make_paper_step

    spec = wmr_gym.PlantSpec("voltage_drive", "motors driven by voltages", ("X",), ("v_L", "v_R"), make_paper_step)
    with pytest.raises(ValueError, match=r"inputs \['v_L', 'v_R'\] are not among the controllers' commands"):
        wmr_gym.register_plant(spec)
    assert "voltage_drive" not in wmr_gym.available_plants()
    with pytest.raises(ValueError, match="already registered"):
        wmr_gym.register_plant(wmr_gym.PlantSpec("paper", "again", ("X",), ("tau_L",), make_paper_step))


def test_a_plant_name_or_dict_reaches_the_problem_and_one_batch_runs_one_model():
    assert make_problem("circle", plant="physical").plant.model == "physical"
    opts = make_problem("circle", plant={"model": "physical", "model_params": {"wheel_inertia": 1e-3}}).plant
    assert opts.model_params == PhysicalParams(wheel_inertia=1e-3)
    with pytest.raises(ValueError, match="plant model's name"):
        make_problem("circle", plant=3)
    with pytest.raises(ValueError, match="one batch runs one plant model"):
        plant_step(RobotParams(), [PlantOptions(), PlantOptions(model="physical")], DT)


def _no_slip_rhs(robot, iw, u):
    a, g = body_matrices(robot, PhysicalParams(wheel_inertia=iw))
    drive = np.array([u[2] + u[3], u[3] - u[2]])

    def rhs(_t, y):
        v, w = y[3], y[4]
        return [v * np.cos(y[2]), v * np.sin(y[2]), w, a[0] * v + g[0] * drive[0], a[1] * w + g[1] * drive[1]]

    return rhs


def test_no_slip_step_matches_the_ode_it_integrates():
    """The model from Newton's laws with the tractions eliminated, integrated by solve_ivp over one period."""
    robot = PlantOptions(mass_factor=1.3, friction_factor=2.0).plant_params(RobotParams())
    rng = np.random.default_rng(4)
    pose, body = rng.normal(size=(6, 3)), rng.normal(size=(6, 2)) * 0.4
    u = rng.normal(size=(6, 4))
    step = plant_step(RobotParams(), PlantOptions(model="physical", mass_factor=1.3, friction_factor=2.0), DT)
    r, b = robot.wheel_radius, robot.track_width / 2
    x = np.column_stack([body, (body[:, 0] - b * body[:, 1]) / r, (body[:, 0] + b * body[:, 1]) / r])
    new_pose, new_x = step(pose, x, u)
    for i in range(6):
        y0 = [*pose[i], *body[i]]
        sol = solve_ivp(_no_slip_rhs(robot, 2.5e-4, u[i]), (0, DT), y0, rtol=1e-12, atol=1e-14, method="DOP853")
        np.testing.assert_allclose(new_x[i, :2], sol.y[3:, -1], rtol=1e-10, atol=1e-13)
        # the arc of the mean speed is O(h^3): 6e-6 m here, where V changes by up to 20 % within the period
        np.testing.assert_allclose(new_pose[i], sol.y[:3, -1], atol=2e-5)
    np.testing.assert_allclose(new_x[:, 2], (new_x[:, 0] - b * new_x[:, 1]) / r)  # the wheels roll
    np.testing.assert_allclose(new_x[:, 3], (new_x[:, 0] + b * new_x[:, 1]) / r)


def test_the_body_forces_do_not_drive_the_physical_plant():
    """The rule of docs/design.md#plants: the motors carry the wheel torques; F_L, F_R are dropped."""
    step = plant_step(RobotParams(), PlantOptions(model="physical"), DT)
    pose, x = np.zeros((2, 3)), np.zeros((2, 4))
    u = np.array([[100.0, -50.0, 0.3, 0.2], [0.0, 0.0, 0.3, 0.2]])
    p, s = step(pose, x, u)
    np.testing.assert_array_equal(p[0], p[1])
    np.testing.assert_array_equal(s[0], s[1])


@pytest.mark.parametrize("plant", ["physical", {"model": "physical", "torque_limit": 0.5, "mass_factor": 1.2}])
def test_the_compiled_physical_loop_equals_the_numpy_one(plant):
    """Bit for bit: under the torque limit 1e-16 anywhere grows to percent in the cost, so the numpy
    loop's transcendental functions are libm's, as the compiled loop's are (wmr_gym.libm)."""
    rng = np.random.default_rng(5)
    fast, ref = make_problem("figure8", plant=plant), make_problem("figure8", plant=plant, backend="numpy")
    lo, hi = np.array(fast.bounds).T
    x = lo + (hi - lo) * rng.random((6, lo.size))
    a, b = fast.run(fast.build(x)), ref.run(ref.build(x))
    np.testing.assert_array_equal(a.diverged, b.diverged)
    np.testing.assert_array_equal(a.cost, b.cost)


@pytest.mark.parametrize("plant", [None, "physical", {"model": "physical", "torque_limit": 0.5}])
def test_a_run_scores_the_same_bit_for_bit_in_any_batch(plant):
    """A saturated no-slip loop amplifies rounding (1e-14 in the gains moves its cost by 10 %), so a run's
    cost must not depend on its batch: the LQR is solved row by row whatever the batch size."""
    problem = make_problem("s_shape", plant=plant)
    lo, hi = np.array(problem.bounds).T
    x = lo + (hi - lo) * np.random.default_rng(1).random((20, lo.size))
    batch = problem.run(problem.build(x)).cost
    single = np.array([problem.run(problem.build(x[i : i + 1])).cost[0] for i in range(20)])
    np.testing.assert_array_equal(batch, single)


def test_scenarios_apply_to_the_physical_plant():
    """With 0.5 N m motors the box's middle gains track the physical circle (unlimited, their start-up chatters
    at tens of m/s and the runaway rule ends it): a doubled mass then changes the cost."""
    heavy = make_problem("circle", plant={"model": "physical", "mass_factor": 2.0, "torque_limit": 0.5})
    nominal = make_problem("circle", plant={"model": "physical", "torque_limit": 0.5})
    x = np.array(nominal.bounds).mean(axis=1)[None]
    runs = [p.run(p.build(x)) for p in (heavy, nominal)]
    assert not any(r.diverged[0] for r in runs) and runs[0].cost[0] != runs[1].cost[0]
    robust = make_robust_objective("circle", k=3, plant="physical")
    assert {s.model for s in robust.scenario_plants} == {"physical"}
    assert np.all(np.isfinite(robust(x)))


def test_the_env_runs_the_plant_it_is_given():
    """The env's episode on the physical plant scores what the physical objective scores, not eq. 22's cost."""
    env = gym.make("WMRTrack-v0", task="circle", plant="physical")
    env.reset(seed=0)
    env.action_space.seed(0)
    _, reward, *_, info = env.step(env.action_space.sample())
    env.close()
    gains = info["gains"][None]
    assert info["cost"] == pytest.approx(make_objective("circle", plant="physical")(gains)[0], rel=1e-12)
    assert info["cost"] != pytest.approx(make_objective("circle")(gains)[0], rel=1e-6)
    assert reward == pytest.approx(-info["cost"])


def test_exact_gradients_run_through_the_physical_plant():
    objective = make_objective("circle", plant="physical")
    x = np.array(objective.bounds).mean(axis=1)[None]
    value, grad = objective.value_and_grad(x)
    h = 1e-6 * np.maximum(np.abs(x[0]), 1.0)
    for j in (0, 5, 10):
        e = np.zeros_like(x)
        e[0, j] = h[j]
        fd = (objective(x + e)[0] - objective(x - e)[0]) / (2 * h[j])
        assert grad[0, j] == pytest.approx(fd, rel=1e-4, abs=1e-9)
    assert value[0] == pytest.approx(objective(x)[0])


needs_mujoco = pytest.mark.skipif(importlib.util.find_spec("mujoco") is None, reason="the mujoco extra")


@needs_mujoco
def test_mujoco_agrees_with_the_physical_plant_under_the_same_torques():
    """The oracle of both: high friction, torques the tyres carry (under 0.1 N m), 3 s of held commands.
    Stated tolerance: 1 mm and 1 mrad in pose, 1 % of the peak in V and omega, 2 % in the wheel speeds."""
    n, steps = 4, 150
    rng = np.random.default_rng(0)
    t = np.arange(steps) * DT
    u = np.zeros((steps, n, 4))
    for i in range(n):
        a, c = rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.03, 0.03, 2)
        u[:, i, 2] = 0.03 + a[0] * np.sin(2 * t) + c[0]
        u[:, i, 3] = 0.03 + a[1] * np.cos(1.5 * t) + c[1]
    traj = {}
    for model in ("physical", "mujoco"):
        stepper = plant_step(RobotParams(), PlantOptions(model=model), DT).start(np.zeros((n, 3)), np.zeros((n, 4)))
        pose, x, rows = np.zeros((n, 3)), np.zeros((n, 4)), []
        for k in range(steps):
            pose, x = stepper(pose, x, u[k])
            rows.append(np.concatenate([pose, x], axis=1))
        traj[model] = np.array(rows)
    phys, mj = traj["physical"], traj["mujoco"]
    assert np.abs(phys[..., 0:2] - mj[..., 0:2]).max() < 1e-3
    assert np.abs(phys[..., 2] - mj[..., 2]).max() < 1e-3
    for j, share in ((3, 0.01), (4, 0.01), (5, 0.02), (6, 0.02)):
        assert np.abs(phys[..., j] - mj[..., j]).max() < share * np.abs(phys[..., j]).max()
    assert np.abs(phys[-1, :, 2]).max() > 0.01  # they turned


@needs_mujoco
def test_mujoco_scores_a_blown_up_run_as_diverged_without_printing(capfd):
    problem = make_problem("s_shape", plant="mujoco", sim={"max_control": 1e12, "max_position_error": 1e9})
    result = problem.run(problem.build(np.array(PAPER_GAINS)[None]))
    assert result.diverged[0] and result.diverge_time[0] < 1.0
    assert "unstable" not in capfd.readouterr().out


@needs_mujoco
def test_mujoco_is_numpy_only_and_checks_its_substeps():
    with pytest.raises(ValueError, match="no compiled form"):
        problem = make_problem("circle", plant="mujoco", backend="compiled")
        problem.run(problem.build(np.array(PAPER_GAINS)[None]))
    with pytest.raises(ValueError, match="substeps"):
        plant_step(RobotParams(), PlantOptions(model="mujoco", model_params={"substeps": 10}), DT)
    with pytest.raises(ValueError, match="two steps"):
        PlantOptions(model="mujoco", model_params={"solref_timeconst": 0.001})
    with pytest.raises(ValueError, match="no exact gradient"):
        make_objective("circle", plant="mujoco").value_and_grad(np.array(PAPER_GAINS)[None])


def test_the_vector_env_takes_a_plant():
    """The vector env's rewards are the physical plant's, run by run (a single env on that plant, the same
    actions), and not the paper plant's: an ignored ``plant=`` fails here."""
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (3, 11)).astype(np.float32)

    def vector_rewards(plant):
        envs = gym.make_vec("WMRTrack-v0", num_envs=3, vectorization_mode="vector_entry_point", task="circle",
                            plant=plant)  # fmt: skip
        envs.reset(seed=0)
        rewards = envs.step(actions)[1]
        envs.close()
        return rewards

    single = gym.make("WMRTrack-v0", task="circle", plant="physical")
    single.reset(seed=0)
    expected = np.array([single.step(a)[1] for a in actions])
    physical = vector_rewards("physical")
    np.testing.assert_allclose(physical, expected, rtol=1e-12)
    assert not np.allclose(physical, vector_rewards("paper"), rtol=1e-6)


@needs_mujoco
def test_mujoco_tyres_slip_on_a_low_friction_floor_and_roll_on_a_high_one():
    """0.5 N m held on both wheels: within the traction of mu = 1 (0.98 N m a wheel), beyond that of mu = 0.1."""
    slip = {}
    for mu in (1.0, 0.1):
        plant = PlantOptions(model="mujoco", model_params={"floor_friction": mu})
        stepper = plant_step(RobotParams(), plant, DT).start(np.zeros((1, 3)), np.zeros((1, 4)))
        pose, x = np.zeros((1, 3)), np.zeros((1, 4))
        for _ in range(25):
            pose, x = stepper(pose, x, np.array([[0.0, 0.0, 0.5, 0.5]]))
        rolling = x[0, 0] / RobotParams().wheel_radius  # the wheel speed that rolling without slip would give
        slip[mu] = x[0, 2] / rolling - 1.0
    assert abs(slip[1.0]) < 0.02 and slip[0.1] > 0.2  # measured: 0.0 and 0.46 after 0.5 s


@pytest.mark.slow
def test_without_mujoco_the_plant_names_the_extra():
    """A real interpreter in which ``import mujoco`` fails (sys.modules entry None, as for a missing package)."""
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['mujoco'] = None\n"
        "import numpy as np, wmr_gym\n"
        "p = wmr_gym.make_problem('circle', plant='mujoco')\n"
        "try:\n"
        "    p.run(p.build(np.array(wmr_gym.PAPER_GAINS)[None]))\n"
        "except ImportError as exc:\n"
        "    print('ImportError:', exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "ImportError:" in out.stdout and "wmrtrack[mujoco]" in out.stdout
