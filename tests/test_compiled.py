"""The compiled loop against the numpy reference loop, for every controller and option.

Both backends run the same closed loop (``wmr_gym.simulator``); these tests hold them
to 1e-9 relative in every metric and in the traces, over random parameters inside
each controller's box, on every task, with scenarios, sensor noise (same seeds),
ragged per-run tasks, saturation and divergence.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym import PlantOptions, SimConfig, available_controllers, controller_spec, make_objective, make_task, simulate
from wmr_gym.controllers import (
    CascadeController,
    ControllerSpec,
    KinematicLaw,
    LawKernel,
    LQRDynamics,
    register_controller,
)
from wmr_gym.jit import kernel, resolve_backend
from wmr_gym.objective import make_robust_objective
from wmr_gym.tasks.trajectories import Segment, SegmentTask

RTOL = 1e-9
METRICS = ("cost", "mse", "effort", "peak_torque", "peak_force", "peak_speed", "peak_turn_rate", "diverge_time")
TRACES = ("pose", "errors", "state", "command", "inputs")

#: The reason every test here is skipped without numba; tests/conftest.py says so in the run's summary. The
#: tests name both backends explicitly, so $WMRTRACK_BACKEND=numpy (the default backend) does not skip them.
NO_KERNEL = "backend equivalence not checked: the compiled backend is unavailable (numba missing or failing)"
pytestmark = pytest.mark.skipif(resolve_backend("compiled") != "compiled", reason=NO_KERNEL)


def random_params(name: str, n: int, seed: int) -> np.ndarray:
    b = np.array(controller_spec(name).bounds)
    return b[:, 0] + np.random.default_rng(seed).random((n, b.shape[0])) * (b[:, 1] - b[:, 0])


def assert_agree(a, b, *, traces: bool = False) -> None:
    np.testing.assert_array_equal(a.diverged, b.diverged)
    for key in METRICS:
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=RTOL, atol=0, err_msg=key)
    if traces:
        np.testing.assert_array_equal(a.traces.t, b.traces.t)
        np.testing.assert_array_equal(a.traces.reference, b.traces.reference)
        for key in TRACES:
            x, y = getattr(a.traces, key), getattr(b.traces, key)
            scale = np.maximum(np.abs(y).max(axis=1, keepdims=True), 1e-12)  # per run and channel
            np.testing.assert_allclose(x / scale, y / scale, rtol=0, atol=RTOL, err_msg=key)


def both(make, *args, **kwargs):
    return make(*args, backend="compiled", **kwargs), make(*args, backend="numpy", **kwargs)


#: mppi has its own equivalence tests (tests/test_mppi.py): 56,000 rollouts a step are slow in numpy, and at
#: random weights its closed loop is chaotic, so two summation orders part after ~100 steps.
COMPILED = [n for n in available_controllers() if controller_spec(n).compiled and n != "mppi"]


@pytest.mark.parametrize("task", ["s_shape", "circle", "figure8"])
@pytest.mark.parametrize("name", COMPILED)
def test_backends_agree_for_every_controller_and_task(name, task):
    fast, ref = both(make_objective, task, controller=name)
    params = random_params(name, 5, seed=len(name))
    assert_agree(fast.evaluate(params), ref.evaluate(params))


@pytest.mark.parametrize("name", ["lqr_fopid", "kanayama_lqr", "bsc_fopid"])
def test_backends_agree_in_the_traces_with_saturation_and_divergence(name, short_task):
    plant = PlantOptions(torque_limit=20.0, force_limit=30.0, disturbance_torque=0.3)
    sim = SimConfig(max_position_error=0.05)
    fast, ref = both(make_objective, short_task, controller=name, plant=plant, sim=sim)
    spec = controller_spec(name)
    unstable = np.array(spec.default)
    unstable[[i for i, iv in enumerate(spec.intervals) if iv.lo == -np.inf]] = -20.0  # gains of either sign
    params = np.vstack([random_params(name, 4, seed=3), np.array(spec.bounds)[:, 1], unstable])
    a, b = fast.evaluate(params, record=True), ref.evaluate(params, record=True)
    assert a.diverged.any() and not a.diverged.all()  # both regimes are exercised
    assert np.any(np.abs(b.traces.torques) >= 20.0 - 1e-12)  # and the saturation
    assert_agree(a, b, traces=True)


def test_backends_agree_on_robust_scenarios_with_noise():
    fast, ref = both(make_robust_objective, "circle", k=4, seed=5, sim={"dt": 0.05})
    assert any(sc.plant.noisy for sc in fast.scenarios)
    params = random_params("lqr_fopid", 3, seed=7)
    np.testing.assert_allclose(fast.scenario_costs(params), ref.scenario_costs(params), rtol=RTOL, atol=0)


def test_backends_agree_on_ragged_tasks_offsets_noise_and_per_run_plants():
    tasks = [
        SegmentTask("a", (0, 0, 0), [Segment(0.15, 0.0, 1.0), Segment(0.15, 0.5, 1.0)]),
        make_task("circle"),
        SegmentTask("b", (0.2, -0.1, 0.3), [Segment(0.1, -0.4, 2.5)]),
    ]
    n = 6
    per_run = [tasks[i % 3] for i in range(n)]
    plants = [
        PlantOptions(mass_factor=1.0 + 0.1 * i, pose_noise_sd=1e-3 * (i % 2), velocity_noise_sd=1e-3, torque_limit=40.0)
        for i in range(n)
    ]
    offsets = np.random.default_rng(0).normal(0, 0.02, (n, 3))
    params = random_params("lqr_fopid", n, seed=11)
    runs = [
        simulate(
            controller_spec("lqr_fopid").controller(params),
            per_run,
            plant=plants,
            seeds=list(range(n)),
            initial_offset=offsets,
            record=True,
            sim=SimConfig(dt=0.05),
            backend=backend,
        )
        for backend in ("compiled", "numpy")
    ]
    assert_agree(*runs, traces=True)
    assert runs[0].traces.reference.shape == (n, runs[0].traces.t.size, 5)


def test_vector_env_contexts_agree_across_backends():
    envs = [gym.make_vec("WMRTrack-v0", num_envs=4, contexts=True, backend=b) for b in ("compiled", "numpy")]
    actions = np.random.default_rng(1).uniform(-1, 1, (4, 11))
    out = []
    for env in envs:
        env.reset(seed=3)
        out.append(env.step(actions)[4])
    np.testing.assert_allclose(out[0]["cost"], out[1]["cost"], rtol=RTOL, atol=0)
    np.testing.assert_allclose(out[0]["peak_torque"], out[1]["peak_torque"], rtol=RTOL, atol=0)


def test_a_diverged_run_repeats_its_last_sample_on_both_backends(short_task):
    res = make_objective(short_task, sim={"max_position_error": 0.05}).evaluate(
        np.array([[-40.0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1]]), record=True
    )
    assert res.diverged[0]
    k = int(round(res.diverge_time[0] / 0.02))
    tail = res.traces.errors[0, k:]
    assert k < res.traces.t.size - 1 and np.all(tail == tail[0])


def test_take_selects_runs_of_results_and_traces():
    res = make_objective("circle", sim={"dt": 0.05}).evaluate(random_params("lqr_fopid", 4, seed=2), record=True)
    one = res.take(2)
    assert len(one) == 1 and one.cost[0] == res.cost[2]
    np.testing.assert_array_equal(one.traces.pose[0], res.traces.pose[2])
    two = res.take([3, 0])
    np.testing.assert_array_equal(two.mse, res.mse[[3, 0]])


def test_bad_input_is_rejected_before_the_kernel_on_both_backends():
    for backend in ("compiled", "numpy"):
        with pytest.raises(ValueError, match="available controllers: .*kanayama_lqr"):
            make_objective("circle", controller="lyapunov", backend=backend)
        obj = make_objective("circle", controller="kanayama_lqr", backend=backend)
        with pytest.raises(ValueError, match=r"\(n, 9\).*k1, k2, k3, q1"):
            obj(np.zeros((2, 11)))
        bad = np.array(controller_spec("kanayama_lqr").default)[None].repeat(2, axis=0)
        bad[1, 4] = np.nan
        with pytest.raises(ValueError, match=r"\[1, q2\]=nan"):
            obj(bad)
        bad[1, 4] = -1.0
        with pytest.raises(ValueError, match=r"\[1, q2\]=-1 not in \[0, inf\)"):
            obj(bad)
    with pytest.raises(ValueError, match="unknown backend"):
        make_objective("circle", backend="cuda")
    with pytest.raises(ValueError, match="controller_config="):
        make_objective("circle", controller={"lookahead": 0.2})


def test_a_numpy_only_controller_runs_on_numpy_and_refuses_compiled(short_task):
    from wmr_gym.controllers import CascadeController, FOPIDKinematics, LQRDynamics

    class PlainKinematics(FOPIDKinematics):
        def kernel(self, **_):  # no compiled form
            return None

    base = controller_spec("lqr_fopid").controller(random_params("lqr_fopid", 2, seed=1))
    ctrl = CascadeController(PlainKinematics(base.params[:, :5], 0.1), base.dynamic, 2)
    assert isinstance(base.dynamic, LQRDynamics)
    res = simulate(ctrl, short_task)  # default backend: numpy for this one
    np.testing.assert_allclose(res.cost, simulate(base, short_task).cost, rtol=RTOL)
    with pytest.raises(ValueError, match="no compiled form"):
        simulate(ctrl, short_task, backend="compiled")


def test_gym_make_tunes_any_registered_controller():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("WMRTrack-v0", controller="kanayama_lqr", task="circle")
    assert env.action_space.shape == (9,)
    check_env(env.unwrapped, skip_render_check=True)
    env.reset(seed=0)
    info = env.step(np.zeros(9))[4]
    assert info["gains"].shape == (9,) and not info["diverged"]
    assert gym.make("WMRTrack-v0").action_space.shape == (11,)  # the default stays the hybrid


@pytest.mark.slow
def test_the_numpy_fallback_without_numba_warns_once_and_gives_the_same_costs(tmp_path):
    code = textwrap.dedent(
        """
        import sys, warnings
        sys.modules["numba"] = None  # import numba now fails
        warnings.simplefilter("always")
        with warnings.catch_warnings(record=True) as caught:
            import numpy as np, wmr_gym
            obj = wmr_gym.make_objective("circle", sim={"dt": 0.05})
            a = obj(np.array(obj.problem.controller.default)[None])
            b = obj(np.array(obj.problem.controller.default)[None])
        msgs = [str(w.message) for w in caught if "compiled simulator is unavailable" in str(w.message)]
        print(len(msgs), repr(float(a[0])))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out[0] == "1"
    spec = controller_spec("lqr_fopid")
    here = make_objective("circle", sim={"dt": 0.05})(np.array(spec.default)[None])
    assert float(out[1]) == pytest.approx(float(here[0]), rel=RTOL)


@pytest.mark.slow
def test_environment_variable_forces_numpy():
    code = "import wmr_gym.jit as j; print(j.resolve_backend(None), j.resolve_backend('compiled'))"
    env = {**os.environ, "WMRTRACK_BACKEND": "numpy"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.split()[0] == "numpy"
    bad = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env={**env, "WMRTRACK_BACKEND": "x"}
    )
    assert bad.returncode != 0 and "not a backend" in bad.stderr


@pytest.mark.slow
def test_kernels_pass_with_numba_bounds_checking(tmp_path):
    """Every controller, noise, ragged tasks and traces, compiled with NUMBA_BOUNDSCHECK=1."""
    code = textwrap.dedent(
        """
        import numpy as np, wmr_gym
        from wmr_gym import PlantOptions, make_objective, available_controllers, controller_spec
        from wmr_gym.objective import make_robust_objective
        for name in [n for n in available_controllers() if controller_spec(n).compiled]:
            b = np.array(controller_spec(name).bounds)
            p = b[:, 0] + np.random.default_rng(0).random((3, b.shape[0])) * (b[:, 1] - b[:, 0])
            for backend in ("compiled", "numpy"):
                r = make_objective("circle", controller=name, sim={"dt": 0.1}, backend=backend,
                                   plant=PlantOptions(torque_limit=30.0)).evaluate(p, record=True)
            print(name, r.cost.tolist())
        make_robust_objective("figure8", k=3, sim={"dt": 0.1})(np.array(controller_spec("lqr_fopid").default)[None])
        """
    )
    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    assert len(out.stdout.splitlines()) == 10  # the built-in compiled controllers, rpp, stanley and mppi included


def test_wmr_gym_registers_every_controller_of_the_paper_comparison():
    from baselines import PAPER_COMPARISON

    assert set(wmr_gym.available_controllers()) >= set(PAPER_COMPARISON)


# --- a controller added from outside the package: one law, one registration ---------


@kernel
def _proportional_step(p, s, err, ref, out):
    out[0] = ref[3] * math.cos(err[2]) + p[0] * err[0]
    out[1] = ref[4] + p[1] * (err[2] + math.atan(err[1] / 0.1))


class ProportionalKinematics(KinematicLaw):
    """V_c = v_d cos e3 + k_v e1, omega_c = omega_d + k_w (e3 + atan(e2 / 0.1))."""

    def __init__(self, params: np.ndarray) -> None:
        self.p = np.atleast_2d(np.asarray(params, dtype=float))

    def reset(self, *, dt, horizon, n_runs) -> None:
        pass

    def __call__(self, err, ref):
        v = ref[..., 3] * np.cos(err[:, 2]) + self.p[:, 0] * err[:, 0]
        w = ref[..., 4] + self.p[:, 1] * (err[:, 2] + np.arctan(err[:, 1] / 0.1))
        return np.stack([v, w], axis=1)

    def kernel(self, *, dt, horizon, n_runs) -> LawKernel:
        return LawKernel(_proportional_step, self.p, np.zeros((self.p.shape[0], 0)))


def _build_p_lqr(p, robot, config):
    full = np.concatenate([p[:, 2:6], p[:, [6, 6, 7, 7]]], axis=1)
    lqr = LQRDynamics(full[:, :4], full[:, 4:], robot, config)
    return CascadeController(ProportionalKinematics(p[:, :2]), lqr, p.shape[0])


def test_a_controller_registered_from_outside_tunes_through_gym_and_the_objective():
    spec = ControllerSpec(
        name="test_p_lqr",
        label="P + LQR (test)",
        description="a controller defined in a test file",
        param_names=("k_v", "k_w", "q1", "q2", "q3", "q4", "r_force", "r_torque"),
        bounds=((0.0, 3.0), (0.0, 3.0)) + ((0.1, 20.0),) * 6,
        default=(1.0, 1.0, 3.0, 5.0, 1.0, 4.0, 12.0, 5.0),
        domain=("(-inf, inf)",) * 2 + ("[0, inf)",) * 4 + ("(0, inf)",) * 2,
        build=_build_p_lqr,
    )
    register_controller(spec, overwrite=True)
    assert "test_p_lqr" in available_controllers()
    env = gym.make("WMRTrack-v0", controller="test_p_lqr", task="circle")
    assert env.action_space.shape == (8,)
    env.reset(seed=0)
    assert not env.step(np.zeros(8))[4]["diverged"]
    fast, ref = both(make_objective, "circle", controller="test_p_lqr")
    params = random_params("test_p_lqr", 4, seed=0)
    assert_agree(fast.evaluate(params, record=True), ref.evaluate(params, record=True), traces=True)


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_an_empty_batch_gives_empty_results(backend):
    obj = make_objective("circle", backend=backend)
    assert obj(np.zeros((0, 11))).shape == (0,)
    res = obj.evaluate(np.zeros((0, 11)), record=True)
    assert res.mse.shape == (0, 3) and res.traces.pose.shape[0] == 0
    assert make_robust_objective("circle", k=2, backend=backend)(np.zeros((0, 11))).shape == (0,)
    assert make_objective("circle", controller="kanayama_lqr", backend=backend)(np.zeros((0, 9))).shape == (0,)


def test_a_cold_numba_cache_is_told_from_a_warm_one(tmp_path, monkeypatch):
    """The compile notice looks where numba caches the loop kernel (it moved twice: the check must follow it)."""
    from pathlib import Path

    import wmr_gym.loops.compiled as loop
    from wmr_gym.jit import KERNEL_MODULE, cache_is_cold, kernel_cache_dir, sources_fingerprint

    assert Path(loop.__file__).resolve() == (Path(wmr_gym.jit.__file__).resolve().parent / KERNEL_MODULE)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert kernel_cache_dir() == tmp_path / f"wmrtrack-{sources_fingerprint()}"
    assert cache_is_cold()
    (tmp_path / "sub").mkdir()  # an index of another version of the sources is not this one's
    (tmp_path / "sub" / f"{Path(KERNEL_MODULE).stem}._loop_body-1.py311.nbi").write_bytes(b"")
    assert cache_is_cold()
    (kernel_cache_dir() / "loops_x").mkdir(parents=True)
    (kernel_cache_dir() / "loops_x" / f"{Path(KERNEL_MODULE).stem}._loop_body-1.py311.nbi").write_bytes(b"")
    assert not cache_is_cold()


COST_OF_ONE_POINT = """
import numpy as np
import wmr_gym
print(wmr_gym.__file__)
print(repr(float(wmr_gym.make_objective("s_shape")(np.full((1, 11), 0.5))[0])))
"""


@pytest.mark.slow
def test_a_changed_helper_in_another_file_compiles_afresh_instead_of_loading_stale_code(tmp_path):
    """numba checks a cached kernel against its own file only: the FOPID law's kernel (controllers/fopid.py)
    inlines the fractional memory's step (fractional.py), so editing that step left the law's cache "valid"
    and its old machine code ran. A copy of the package, its cache warm, then the step edited."""
    import shutil
    from pathlib import Path

    src = tmp_path / "src"
    shutil.copytree(Path(wmr_gym.__file__).parent, src / "wmr_gym", ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def cost() -> float:
        done = subprocess.run(
            [sys.executable, "-c", COST_OF_ONE_POINT], env=env, cwd=tmp_path, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr
        where, value = done.stdout.split()
        assert Path(where).resolve().is_relative_to(src.resolve())  # the copy ran, not the installed package
        return float(value)

    first = cost()
    assert cost() == first  # loaded from the cache: the same bits
    step = src / "wmr_gym" / "fractional.py"
    text = step.read_text()
    assert text.count("    return int_a, der_a, int_b, der_b\n") == 1
    step.write_text(
        text.replace("    return int_a, der_a, int_b, der_b\n", "    return 2.0 * int_a, der_a, 2.0 * int_b, der_b\n")
    )
    assert cost() != first  # the edited step ran


def test_the_paper_pair_called_directly_gives_the_pointer_path_bit_for_bit():
    """The loop calls the paper's two laws directly (a flag in its scalars); the same laws compiled as other
    functions go through the first-class pointers: the accumulators must agree to the bit, noise included."""
    from dataclasses import replace

    from wmr_gym.loops.compiled import run_loop
    from wmr_gym.problem import make_problem
    from wmr_gym.simulator import loop_inputs, prepare_batch

    problem = make_problem("figure8", plant={"pose_noise_sd": 0.01, "torque_limit": 3.0})
    lo, hi = problem.bounds[:, 0], problem.bounds[:, 1]
    gains = lo + np.random.default_rng(4).random((12, lo.size)) * (hi - lo)
    batch = prepare_batch(12, problem.task, robot=problem.robot, plant=problem.plant, sim=problem.sim, seeds=range(12))
    inputs = loop_inputs(batch, problem.sim)
    kin, dyn = problem.build(gains).kernels(dt=batch.dt, horizon=batch.t.size * batch.dt, x=batch.x0)
    twin_kin = replace(kin, step=kernel(kin.step.py_func))  # the same source, another compiled function
    twin_dyn = replace(dyn, step=kernel(dyn.step.py_func))
    for n in (1, 12):
        per_run = ("task_index", "run_steps", "duration", "pose0", "x0", "plant", "actuation", "noise", "runaway")
        sub = replace(inputs, **{f: getattr(inputs, f)[:n] for f in per_run})
        rows = [replace(k, params=k.params[:n], state=k.state[:n]) for k in (kin, dyn, twin_kin, twin_dyn)]
        direct = run_loop(rows[0], rows[1], sub, record=True)
        pointer = run_loop(rows[2], rows[3], sub, record=True)
        for field in ("sq", "effort", "peak_u", "peak_x", "alive", "t_div", "rec"):
            np.testing.assert_array_equal(getattr(direct, field), getattr(pointer, field), err_msg=f"{field} n={n}")


def test_the_caputo_tail_rows_give_the_loop_the_computed_tail_bit_for_bit():
    """The FOPID law reads the factors of Caputo's e(0) correction from the tail rows the loop appends to its
    reference samples (one table a batch) instead of computing J exponentials per run and sample. With
    e(0) != 0 (an initial offset and sensor noise), on one thread and on several, traces included, the loop
    gives the same bits as without the rows, and as with the rows of another memory (which it must not read)."""
    from dataclasses import replace

    from wmr_gym.loops.compiled import run_loop
    from wmr_gym.problem import make_problem
    from wmr_gym.simulator import loop_inputs, prepare_batch

    problem = make_problem("s_shape", plant={"pose_noise_sd": 0.002})
    lo, hi = problem.bounds[:, 0], problem.bounds[:, 1]
    gains = lo + np.random.default_rng(5).random((12, lo.size)) * (hi - lo)
    batch = prepare_batch(12, problem.task, robot=problem.robot, plant=problem.plant, sim=problem.sim,
                          seeds=range(12), initial_offset=np.array([0.02, -0.01, 0.04]))  # fmt: skip
    inputs = loop_inputs(batch, problem.sim)
    horizon = batch.t.size * batch.dt
    kin, dyn = problem.build(gains).kernels(dt=batch.dt, horizon=horizon, x=batch.x0)
    assert kin.tail_memory == (batch.dt, horizon)
    for n in (3, 12):
        per_run = ("task_index", "run_steps", "duration", "pose0", "x0", "plant", "actuation", "noise", "runaway")
        sub = replace(inputs, **{f: getattr(inputs, f)[:n] for f in per_run})
        rows = [replace(k, params=k.params[:n], state=k.state[:n]) for k in (kin, dyn)]
        tailed = run_loop(rows[0], rows[1], sub, record=True)
        for memory in (None, (batch.dt, 1000.0)):
            other = run_loop(replace(rows[0], tail_memory=memory), rows[1], sub, record=True)
            for field in ("sq", "effort", "peak_u", "peak_x", "alive", "t_div", "rec"):
                np.testing.assert_array_equal(getattr(tailed, field), getattr(other, field), err_msg=f"{field} n={n}")


@pytest.mark.slow
def test_the_first_compare_with_an_empty_cache_says_it_compiles_and_the_second_does_not(tmp_path):
    """Issue 18's friction: a fresh install sat at 0 % for about 20 s while numba compiled, saying nothing."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    grid = ["--tuners", "random", "--tasks", "circle", "--budget", "20", "--seeds", "0", "--no-progress"]

    def run(out: str) -> str:
        done = subprocess.run(
            [sys.executable, "-m", "tuners.compare", *grid, "--out", str(tmp_path / out), "--export", ""],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stderr
        return done.stderr

    first, second = run("a"), run("b")
    assert first.count("compiling the simulator's kernels") == 1 and "compiled in" in first
    assert "compiling" not in second
