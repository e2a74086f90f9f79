import numpy as np
import pytest

from wmr_gym import (
    PAPER_HYBRID_PARAMS,
    HybridController,
    PlantOptions,
    SimConfig,
    make_objective,
    make_task,
    simulate,
)
from wmr_gym.gains import DEFAULT_GAIN_BOUNDS
from wmr_gym.oracle import simulate_reference

BOUNDS = np.array(DEFAULT_GAIN_BOUNDS)


def random_gains(n, seed=0):
    rng = np.random.default_rng(seed)
    return BOUNDS[:, 0] + rng.random((n, 11)) * (BOUNDS[:, 1] - BOUNDS[:, 0])


def test_paper_gains_track_the_s_shape_with_bounded_error():
    task = make_task("s_shape")
    res = simulate(HybridController(PAPER_HYBRID_PARAMS[None]), task, record=True)
    assert not res.diverged[0]
    err = res.traces.errors[0]
    assert np.abs(err[:, :2]).max() < 0.03  # metres
    assert np.abs(err[:, 2]).max() < 0.15  # radians
    assert np.all(res.mse[0] < [1e-4, 1e-4, 3e-3])
    # the start-up error settles before the first arc (t = 3.33 s), as in the paper's Fig. 5
    t = res.traces.t
    startup = np.abs(err[t < 1.0, 0]).max()
    assert 1e-3 < startup < 0.02
    assert np.abs(err[(t > 2.0) & (t < 3.3), :2]).max() < 0.2 * startup


@pytest.mark.parametrize("task_name", ["s_shape", "circle", "figure8"])
def test_simulator_agrees_with_the_solve_ivp_reference(task_name):
    task = make_task(task_name)
    gains = random_gains(3, seed=1)
    fast = simulate(HybridController.from_gains(gains), task)
    ref = simulate_reference(HybridController.from_gains(gains), task)
    np.testing.assert_allclose(fast.cost, ref.cost, rtol=1e-3)
    np.testing.assert_allclose(fast.mse, ref.mse, rtol=2e-3, atol=1e-9)
    np.testing.assert_allclose(fast.peak_torque, ref.peak_torque, rtol=1e-3)


def test_batched_equals_one_run_at_a_time():
    task = make_task("circle")
    gains = random_gains(6, seed=2)
    batch = simulate(HybridController.from_gains(gains), task)
    for i in range(6):
        single = simulate(HybridController.from_gains(gains[i : i + 1]), task)
        np.testing.assert_allclose(single.cost, batch.cost[i : i + 1], rtol=1e-12, atol=0)
        np.testing.assert_allclose(single.mse, batch.mse[i : i + 1], rtol=1e-12, atol=0)


def test_destabilising_gains_diverge_cleanly(short_task):
    obj = make_objective(short_task)
    extreme = np.array([BOUNDS[:, 1], BOUNDS[:, 0], np.r_[BOUNDS[:5, 1], BOUNDS[5:, 0]]])
    aggressive = np.array([[50.0, 0, 20, 0, 0, 0.1, 0.1, 0.1, 0.1, 1e-3, 1e-3]])
    unstable = np.array([[-40.0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1], [-5.0, 0, -5.0, 0, 0, 1, 1, 1, 1, 1, 1]])
    res = obj.evaluate(np.vstack([extreme, aggressive, unstable]))
    assert np.all(np.isfinite(res.cost)) and np.all(np.isfinite(res.peak_torque))
    assert res.diverged[4:].all()
    worst = obj.problem.sim.worst_tracking_cost
    assert np.all(res.cost[res.diverged] > worst)
    assert np.all(res.cost[~res.diverged] < worst)


def test_earlier_divergence_costs_more(short_task):
    obj = make_objective(short_task, sim={"max_position_error": 0.05})
    res = obj.evaluate(np.array([[-40.0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1], [-2.0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1]]))
    assert res.diverged.all()
    assert res.diverge_time[0] < res.diverge_time[1]
    assert res.cost[0] > res.cost[1]


def test_traces_have_the_documented_shapes(short_task):
    res = simulate(HybridController.from_gains(random_gains(2)), short_task, record=True)
    tr = res.traces
    steps = tr.t.size
    assert tr.pose.shape == (2, steps, 3) and tr.errors.shape == (2, steps, 3)
    assert tr.state.shape == (2, steps, 4) and tr.inputs.shape == (2, steps, 4)
    assert tr.command.shape == (2, steps, 2) and tr.reference.shape == (steps, 5)
    assert tr.torques.shape == (2, steps, 2) and tr.wheel_speeds.shape == (2, steps, 2)
    np.testing.assert_allclose(np.abs(tr.torques).max(axis=(1, 2)), res.peak_torque)


def test_noisy_plant_needs_seeds_and_is_deterministic_per_seed(short_task, global_rng_guard):
    plant = PlantOptions(pose_noise_sd=1e-3, velocity_noise_sd=1e-3)
    g = random_gains(2)
    with pytest.raises(ValueError, match="seeds"):
        simulate(HybridController.from_gains(g), short_task, plant=plant)
    a = simulate(HybridController.from_gains(g), short_task, plant=plant, seeds=[1, 2])
    b = simulate(HybridController.from_gains(g), short_task, plant=plant, seeds=[1, 2])
    c = simulate(HybridController.from_gains(g), short_task, plant=plant, seeds=[3, 4])
    np.testing.assert_array_equal(a.cost, b.cost)
    assert np.all(a.cost != c.cost)


def test_an_integer_seed_draws_the_noise_its_generator_would_draw_every_time(short_task):
    plant = PlantOptions(pose_noise_sd=1e-3, velocity_noise_sd=1e-3)
    g = random_gains(3)
    by_int = [simulate(HybridController.from_gains(g), short_task, plant=plant, seeds=[7, 7, 8]) for _ in range(2)]
    fresh = [np.random.default_rng(s) for s in (7, 7, 8)]
    by_generator = simulate(HybridController.from_gains(g), short_task, plant=plant, seeds=fresh)
    for res in by_int:
        np.testing.assert_array_equal(res.cost, by_generator.cost)
    shared = np.random.default_rng(7)  # one generator twice: two different draws, as before
    twice = simulate(HybridController.from_gains(g[:2]), short_task, plant=plant, seeds=[shared, shared])
    assert twice.cost[0] == by_int[0].cost[0] and twice.cost[1] != by_int[0].cost[1]


def test_plant_options_change_the_plant(short_task):
    g = np.tile(random_gains(1), (1, 1))
    nominal = simulate(HybridController.from_gains(g), short_task)
    for plant in [
        PlantOptions(mass_factor=1.5),
        PlantOptions(inertia_factor=0.7),
        PlantOptions(disturbance_torque=0.5),
    ]:
        assert simulate(HybridController.from_gains(g), short_task, plant=plant).cost[0] != nominal.cost[0]
    limited = simulate(HybridController.from_gains(g), short_task, plant=PlantOptions(torque_limit=5.0))
    assert limited.peak_torque[0] <= 5.0 + 1e-12 < nominal.peak_torque[0]


def test_initial_offset_moves_the_start(short_task):
    g = random_gains(1)
    res = simulate(HybridController.from_gains(g), short_task, initial_offset=[0.0, 0.05, 0.0], record=True)
    np.testing.assert_allclose(res.traces.pose[0, 0], [0.0, 0.05, 0.0])
    assert abs(res.traces.errors[0, -1, 1]) < 0.05  # it comes back towards the path
    with pytest.raises(ValueError, match="initial_offset"):
        simulate(HybridController.from_gains(g), short_task, initial_offset=[np.nan, 0, 0])


def test_cost_weights_and_effort_term(short_task):
    g = random_gains(1)
    base = simulate(HybridController.from_gains(g), short_task)
    wt = simulate(HybridController.from_gains(g), short_task, sim=SimConfig(mse_weights=(0.0, 0.0, 1.0)))
    assert wt.cost[0] == pytest.approx(base.mse[0, 2])
    eff = simulate(HybridController.from_gains(g), short_task, sim=SimConfig(effort_weight=1e-3))
    assert eff.cost[0] == pytest.approx(base.cost[0] + 1e-3 * base.effort[0])


def test_per_run_tasks_equal_separate_runs():
    tasks = [make_task("circle"), make_task("s_shape"), make_task("figure8", period=30.0)]
    g = random_gains(3, seed=4)
    batch = simulate(HybridController.from_gains(g), tasks, record=True)
    assert batch.traces.reference.shape[:2] == (3, batch.traces.t.size)
    for i, task in enumerate(tasks):
        one = simulate(HybridController.from_gains(g[i : i + 1]), task)
        np.testing.assert_allclose(batch.cost[i], one.cost[0], rtol=1e-9)
        np.testing.assert_allclose(batch.mse[i], one.mse[0], rtol=1e-9)
        assert batch.diverge_time[i] == task.duration


def test_per_run_plants_equal_separate_runs(short_task):
    plants = [PlantOptions(), PlantOptions(mass_factor=1.4, torque_limit=20.0), PlantOptions(disturbance_torque=-0.3)]
    g = np.tile(random_gains(1, seed=5), (3, 1))
    batch = simulate(HybridController.from_gains(g), short_task, plant=plants)
    for i, plant in enumerate(plants):
        one = simulate(HybridController.from_gains(g[i : i + 1]), short_task, plant=plant)
        np.testing.assert_allclose(batch.cost[i], one.cost[0], rtol=1e-12)
        np.testing.assert_allclose(batch.peak_torque[i], one.peak_torque[0], rtol=1e-12)
    assert len(set(batch.cost)) == 3


def test_a_diverged_run_reports_an_infinite_mse_not_a_partial_one():
    from wmr_gym import make_objective

    obj = make_objective("circle", initial_offset=(3.0, 3.0, 1.0), sim={"dt": 0.1})  # beyond the divergence bound
    res = obj.evaluate(np.array([obj.problem.controller.default]))
    assert res.diverged[0] and np.all(np.isinf(res.mse[0]))
    assert np.isfinite(res.cost[0]) and res.cost[0] > obj.problem.sim.worst_tracking_cost
