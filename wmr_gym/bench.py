"""Benchmark of the simulator: ``python -m wmr_gym.bench [--repeat R] [--dt DT] [--quick]``.

Prints, on the S-shape with random gains inside the bounds (LQR solves included),
the numpy and the compiled backends side by side in one run (medians of R
repeats, the two timed alternately so that the machine's noise hits both):

* milliseconds per episode of one ``WMRTrack-v0`` step (N = 1) and of the batched
  objective at N = 1, 20 and 300; one step's time split into the kernel alone, the
  controller's build and the rest;
* the cost of one value and gradient (all d partials: :mod:`wmr_gym.gradients`) against a
  plain rollout, at N = 1 and 20;
* the compiled loop's thread scaling (numba threads 1 and all);
* compile time: the first call in a fresh process with an empty numba cache, and
  the first call of a second process that finds the cache;
* the memory of a batch of 10,000 runs without traces;
* the solve_ivp reference's time and the simulator's accuracy against it, and the
  cost of the paper's gains against the control period.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import gymnasium as gym
import numpy as np

from wmr_gym.config import SimConfig
from wmr_gym.controllers import HybridController
from wmr_gym.gains import PAPER_HYBRID_PARAMS
from wmr_gym.jit import BACKENDS
from wmr_gym.objective import make_objective
from wmr_gym.oracle import simulate_reference
from wmr_gym.simulator import simulate
from wmr_gym.tasks.trajectories import make_task

__all__ = ["main", "episode_times", "step_seconds", "kernel_step_seconds", "per_step_compute", "compute_rows"]


BLOCK_SECONDS = 0.2


def _median_ms(fns: dict, repeat: int, per: int = 1) -> dict:
    """Median wall time (ms / ``per``) of each function over ``repeat`` blocks, the functions in turn.

    A block calls one function back to back for about :data:`BLOCK_SECONDS` (at least
    once) and counts the mean; alternating blocks lets the machine's noise hit every
    function alike, and back-to-back calls measure the steady state a tuning loop sees.
    """
    times = {k: [] for k in fns}
    calls = {}
    for key, fn in fns.items():
        fn()  # warm: compile or load, fill caches
        t0 = time.perf_counter()
        fn()
        calls[key] = max(1, int(BLOCK_SECONDS / max(time.perf_counter() - t0, 1e-9)))
    for _ in range(repeat):
        for key, fn in fns.items():
            t0 = time.perf_counter()
            for _ in range(calls[key]):
                fn()
            times[key].append((time.perf_counter() - t0) * 1e3 / (per * calls[key]))
    return {k: float(np.median(v)) for k, v in times.items()}


def episode_times(task: str, sim: SimConfig, gains: np.ndarray, repeat: int) -> list[tuple[str, dict]]:
    """[(row label, {backend: ms per episode})] for env.step and the batched objective."""
    rows = []
    envs = {b: gym.make("WMRTrack-v0", task=task, sim=sim, backend=b) for b in BACKENDS}
    action = np.zeros(gains.shape[1], dtype=np.float32)
    for env in envs.values():
        env.reset(seed=0)
    rows.append(
        ("WMRTrack-v0 env.step (N=1)", _median_ms({b: (lambda e=e: e.step(action)) for b, e in envs.items()}, repeat))
    )
    objectives = {b: make_objective(task, sim=sim, backend=b) for b in BACKENDS}
    for n in (1, 20, 300):
        fns = {b: (lambda o=o, n=n: o(gains[:n])) for b, o in objectives.items()}
        rows.append(
            (f"batched objective N={n}", _median_ms(fns, max(1, repeat if n < 300 else repeat // 2 + 1), per=n))
        )
    return rows


def single_episode_parts(task: str, sim: SimConfig, gains: np.ndarray, repeat: int) -> dict[str, float]:
    """ms of one env.step beside its parts: the kernel alone, the controller's build, and the rest."""
    from wmr_gym.loops.compiled import run_loop
    from wmr_gym.problem import make_problem
    from wmr_gym.simulator import _prepared

    problem = make_problem(task, sim=sim, backend="compiled")
    env = gym.make("WMRTrack-v0", problem=problem)
    env.reset(seed=0)
    action = np.zeros(gains.shape[1], dtype=np.float32)
    g = problem.space.from_action(action)[None, :]
    ctrl = problem.build(g)
    batch, inputs = _prepared(1, problem.task, problem.robot, problem.plant, sim, None, None)
    kernels = ctrl.kernels(dt=batch.dt, horizon=batch.t.size * batch.dt, x=batch.x0)
    fns = {
        "env.step": lambda: env.step(action),
        "kernel alone": lambda: run_loop(*kernels, inputs, record=False),
        "controller build": lambda: problem.build(g),
    }
    return _median_ms(fns, repeat)


def gradient_cost(task: str, sim: SimConfig, gains: np.ndarray, repeat: int) -> list[tuple[int, float, float]]:
    """[(N, ms of the plain objective, ms of value_and_grad)] per call at N = 1 and 20, timed alternately."""
    obj = make_objective(task, sim=sim, backend="compiled")
    inside = np.clip(gains, obj.bounds[:, 0], obj.bounds[:, 1])
    out = []
    for n in (1, 20):
        x = inside[:n]
        t = _median_ms({"plain": lambda x=x: obj(x), "grad": lambda x=x: obj.value_and_grad(x)}, repeat)
        out.append((n, t["plain"], t["grad"]))
    return out


def thread_scaling(task: str, sim: SimConfig, gains: np.ndarray, repeat: int) -> list[tuple[int, int, float]]:
    """[(threads, N, ms per episode)] of the compiled backend."""
    import numba

    obj = make_objective(task, sim=sim, backend="compiled")
    full = numba.get_num_threads()
    out = []
    try:
        for threads in sorted({1, full}):
            numba.set_num_threads(threads)
            for n in (20, 300):
                out.append((threads, n, _median_ms({"c": lambda n=n: obj(gains[:n])}, repeat, per=n)["c"]))
    finally:
        numba.set_num_threads(full)
    return out


_PROBE = """
import json, resource, sys, time
t0 = time.perf_counter()
import numpy as np, wmr_gym
t1 = time.perf_counter()
obj = wmr_gym.make_objective("s_shape")
g = np.array(obj.problem.controller.default)[None]
obj(g)
t2 = time.perf_counter()
obj(g)
t3 = time.perf_counter()
n = int(sys.argv[1])
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
if n:
    lo, hi = obj.bounds[:, 0], obj.bounds[:, 1]
    obj(lo + np.random.default_rng(0).random((n, lo.size)) * (hi - lo))
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"import": t1 - t0, "first": t2 - t1, "second": t3 - t2, "rss_mib": (after - before) / 1024}))
"""


def step_seconds(problem, params: np.ndarray, trace) -> np.ndarray:
    """Seconds of each control step of one robot's controller, in Python (its numpy law, or an MPC's solve),
    along a recorded run (``trace``: the :class:`~wmr_gym.simulator.Traces` of one run of ``params``): the
    per-step compute a robot's own computer would spend, as p50/p95/p99 of these."""
    ctrl = problem.build(np.asarray(params, dtype=float)[None, :])
    t = trace.t
    refs = np.asarray(trace.reference if trace.reference.ndim == 2 else trace.reference[0])
    ctrl.reset(dt=problem.sim.dt, horizon=t.size * problem.sim.dt, pose=trace.pose[:, 0], x=trace.state[:, 0])
    if hasattr(ctrl, "preview"):
        ctrl.preview(refs)
    out = np.empty(t.size)
    for k in range(t.size):
        t0 = time.perf_counter()
        ctrl.step(refs[k], trace.pose[:, k], trace.state[:, k])
        out[k] = time.perf_counter() - t0
    return out


def kernel_step_seconds(problem, params: np.ndarray, trace, threads: int = 1) -> np.ndarray:
    """Seconds of each control step of one robot's compiled kinematic law along a recorded run (``trace``, as
    for :func:`step_seconds`): the per-step compute of the law as machine code. MPPI, whose samples split
    across threads, runs them on ``threads`` of numba's threads (its parallel form); other laws on one."""
    import numba

    from wmr_gym.controllers.mppi import MPPIKinematics, mppi_step_parallel
    from wmr_gym.tracking_errors import robot_frame_errors

    ctrl = problem.build(np.asarray(params, dtype=float)[None, :])
    refs = np.asarray(trace.reference if trace.reference.ndim == 2 else trace.reference[0])
    if hasattr(ctrl, "preview"):
        ctrl.preview(refs)
    kin, _ = ctrl.kernels(dt=problem.sim.dt, horizon=trace.t.size * problem.sim.dt, x=trace.state[:, 0])
    p, state = kin.params[0], kin.state[0].copy()
    err = robot_frame_errors(trace.errors[0], trace.pose[0, :, 2])
    parallel = isinstance(ctrl.kinematic, MPPIKinematics) and threads > 1
    out, seconds = np.empty(2), np.empty(trace.t.size)
    saved = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        warm = state.copy()  # the first call compiles (or loads) the kernel: not a control step's compute
        if parallel:
            mppi_step_parallel(p, warm, err[0], refs[0], out, threads)
        else:
            kin.step(p, warm, err[0], refs[0], out)
        for k in range(trace.t.size):
            t0 = time.perf_counter()
            if parallel:
                mppi_step_parallel(p, state, err[k], refs[k], out, threads)
            else:
                kin.step(p, state, err[k], refs[k], out)
            seconds[k] = time.perf_counter() - t0
    finally:
        numba.set_num_threads(saved)
    return seconds


def per_step_compute(problem, params: np.ndarray, trace=None) -> dict:
    """p50, p95 and p99 (µs) of one robot's controller per control step along a run of ``params`` (recorded
    here when ``trace`` is None), and what was timed: MPPI's compiled kernel on one thread, the NMPC's CasADi
    solve, or the numpy law in Python (:func:`kernel_step_seconds`, :func:`step_seconds`)."""
    from wmr_gym.controllers.mppi import MPPIController
    from wmr_gym.controllers.nmpc import NMPCController

    params = np.asarray(params, dtype=float)
    if trace is None:
        trace = problem.evaluate(params[None, :], record=True).traces
    kind = type(problem.build(params[None, :]))
    if issubclass(kind, MPPIController):
        timed, seconds = "compiled, 1 thread", kernel_step_seconds(problem, params, trace, threads=1)
    else:
        timed = "CasADi solve" if issubclass(kind, NMPCController) else "numpy law"
        seconds = step_seconds(problem, params, trace)
    micro = 1e6 * seconds
    return {"timed": timed, **{f"step_us_p{q}": float(np.percentile(micro, q)) for q in (50, 95, 99)}}


def compute_rows(controllers, task: str, **options) -> list[dict]:
    """Per controller, its per-step compute at its default parameters on ``task`` (p50/p95/p99, µs): what
    a robot's computer spends on it every control period (:func:`wmr_gym.bench.per_step_compute`).
    ``options`` go to ``make_problem`` (``sim``, say)."""
    from wmr_gym.problem import make_problem

    rows = []
    for name in controllers:
        problem = make_problem(task, controller=name, **options)
        rows.append({"controller": name, **per_step_compute(problem, np.asarray(problem.controller.default))})
    return rows


def _probe(cache_dir: str, n: int = 0) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    env.pop("WMRTRACK_BACKEND", None)
    out = subprocess.run([sys.executable, "-c", _PROBE, str(n)], capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def compile_and_memory(big: int) -> dict:
    """Fresh-cache and warm-cache first calls in new processes; peak memory of a batch of ``big`` runs."""
    with tempfile.TemporaryDirectory() as cache:
        cold = _probe(cache)
        warm = _probe(cache)
        mem = _probe(cache, big)
    return {"cold": cold, "warm": warm, "memory": mem}


def _print_episode_table(rows) -> None:
    print(f"{'ms per episode':<32} {'numpy':>10} {'compiled':>10} {'speed-up':>9}")
    for label, t in rows:
        print(f"{label:<32} {t['numpy']:>10.3f} {t['compiled']:>10.4f} {t['numpy'] / t['compiled']:>8.0f}x")


def _accuracy(task_name: str, sim: SimConfig, gains: np.ndarray) -> None:
    task = make_task(task_name)
    t0 = time.perf_counter()
    simulate_reference(HybridController.from_gains(gains[:1]), task, sim=sim)
    print(f"\nsolve_ivp reference (N=1): {(time.perf_counter() - t0) * 1e3:.1f} ms per episode")
    fast = simulate(HybridController(PAPER_HYBRID_PARAMS[None]), task, sim=sim).cost[0]
    ref = simulate_reference(HybridController(PAPER_HYBRID_PARAMS[None]), task, sim=sim).cost[0]
    print(f"accuracy (paper gains): simulator cost {fast:.6e}, reference {ref:.6e}, rel. diff {fast / ref - 1:+.2e}")
    print("cost of the paper's gains against the control period (digital controller):")
    for dt in (0.001, 0.005, 0.01, 0.02):
        c = simulate(HybridController(PAPER_HYBRID_PARAMS[None]), task, sim=SimConfig(dt=dt)).cost[0]
        print(f"  dt = {dt * 1e3:4.0f} ms: cost {c:.4e}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m wmr_gym.bench",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--repeat", type=int, default=7, help="repeats per timing, median reported")
    parser.add_argument("--dt", type=float, default=SimConfig().dt, help="control period, s")
    parser.add_argument("--task", default="s_shape", help="task")
    parser.add_argument("--quick", action="store_true", help="fewer repeats, small memory probe")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    try:
        sim = SimConfig(dt=args.dt)
        make_task(args.task)
    except ValueError as exc:
        parser.error(str(exc))
    repeat = 2 if args.quick else args.repeat
    obj = make_objective(args.task, sim=sim)
    lo, hi = obj.bounds[:, 0], obj.bounds[:, 1]
    gains = lo + np.random.default_rng(0).random((300, lo.size)) * (hi - lo)
    steps = int(round(make_task(args.task).duration / args.dt))
    print(f"task {args.task}, dt = {args.dt} s, {steps} samples per episode, medians of {repeat} repeats\n")
    _print_episode_table(episode_times(args.task, sim, gains, repeat))
    parts = single_episode_parts(args.task, sim, gains, repeat)
    rest = parts["env.step"] - parts["kernel alone"] - parts["controller build"]
    print("\none env.step, where the time goes (ms, compiled):")
    print(
        f"  env.step {parts['env.step']:.4f} = kernel alone {parts['kernel alone']:.4f} + controller build "
        f"(LQR solve, FOPID weights) {parts['controller build']:.4f} + the rest (checks, dispatch, result) {rest:.4f}"
    )
    print(f"  env.step / kernel alone = {parts['env.step'] / parts['kernel alone']:.2f} (the aim: 2 or less)")
    print("\nvalue and gradient (all partials, complex step) against a plain rollout, ms per call:")
    for n, plain, grad in gradient_cost(args.task, sim, gains, repeat):
        print(f"  N={n:<3} plain {plain:8.3f}  value_and_grad {grad:8.3f}  ratio {grad / plain:5.1f}x")
    print("\ncompiled loop, thread scaling (ms per episode):")
    for threads, n, ms in thread_scaling(args.task, sim, gains, repeat):
        print(f"  {threads} thread(s), N={n:<4} {ms:.4f}")
    probe = compile_and_memory(1_000 if args.quick else 10_000)
    c, w, m = probe["cold"], probe["warm"], probe["memory"]
    print(f"\nfirst call, empty numba cache: {c['first']:.2f} s (import wmr_gym {c['import']:.2f} s)")
    print(f"first call, second process with the cache: {w['first']:.3f} s (import {w['import']:.2f} s)")
    print(f"peak memory added by a batch of {1_000 if args.quick else 10_000} runs (no traces): {m['rss_mib']:.0f} MiB")
    _accuracy(args.task, sim, gains)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
