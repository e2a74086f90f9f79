"""The compiled closed loop: every control step of every run in one numba kernel.

The same loop as the numpy reference in :mod:`wmr_gym.simulator`, written per run
instead of per batch: for each run (in parallel over runs with ``prange`` when the
batch is large enough to pay for the threads) and each control sample it

1. takes the true world errors (eq. 25) for the metrics,
2. measures the pose and state (plus the pre-drawn sensor noise), rotates the
   measured errors into the robot frame,
3. calls the kinematic law, then the dynamic law (first-class compiled functions:
   :class:`wmr_gym.controllers.base.LawKernel`, so a new controller needs no edit here),
4. checks for divergence, zeroes the input of a diverged run,
5. saturates, adds the disturbance torque, accumulates the metrics and the trace,
6. advances the plant over the period (the plant model's compiled step, a first-class
   function like the laws: :class:`wmr_gym.plants.PlantStep`; eq. 22's exact ZOH step by default).

The kernel is compiled once for the law signature (numba ``FunctionType``; the plant's step
has the same signature) and
cached on disk (``cache=True``): a second process loads it instead of compiling.
The Python side (:func:`run_loop`) checks every shape and dtype before the call.
"""

from __future__ import annotations

import math
import threading
import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from wmr_gym.controllers.base import LawKernel
from wmr_gym.fractional import tail_table
from wmr_gym.jit import HAVE_NUMBA, compile_function, disable_compiled, kernel
from wmr_gym.loops.fast_path import direct_calls
from wmr_gym.loops.layout import (
    ACC_ALIVE,
    ACC_EFFORT,
    ACC_PEAK_U,
    ACC_PEAK_X,
    ACC_SQ,
    ACC_T_DIV,
    ACC_WIDTH,
    INT_LOOP,
    INT_RUN_STEPS,
    INT_TASK,
    INT_WIDTH,
    REAL_DURATION,
    REAL_POSE0,
    REAL_RUNAWAY,
    REAL_WIDTH,
    REAL_X0,
    REC_COMMAND,
    REC_ERRORS,
    REC_INPUTS,
    REC_POSE,
    REC_STATE,
    REC_WIDTH,
    RECORD_FIELDS,
    REF_WIDTH,
    SCAL_BOUND2,
    SCAL_DT,
    SCAL_MAX_CONTROL,
    SCAL_PAPER_LAWS,
    SCAL_PAPER_PLANT,
    SCAL_WIDTH,
)

if HAVE_NUMBA:
    from numba import prange
else:  # pragma: no cover - the numpy backend runs instead
    prange = range

__all__ = [
    "LoopInputs",
    "LoopOutputs",
    "run_loop",
    "loop_scalars",
    "outputs_from_accumulators",
    "RECORD_FIELDS",
    "PARALLEL_MIN_RUNS",
    "PARALLEL_CHUNK",
    "DIRECT_CALLS",
    "with_tail_rows",
]

#: Batches at least this large run on all of numba's threads (``prange``); smaller ones on one.
PARALLEL_MIN_RUNS = 8
#: Runs a thread takes at a time from the shared queue (numba's dynamic scheduling).
PARALLEL_CHUNK = 8


@dataclass(frozen=True)
class LoopInputs:
    """Everything the kernel reads, one row a run (built by the simulator's task preparation).

    refs (n_tasks, T, 5) reference samples; task_index (n,) which row of refs a run
    follows; run_steps (n,) its scored samples; duration (n,) s; t (T,) sample
    times; pose0 (n, 3), x0 (n, 4) start; plant (n, P) the plant model's packed rows
    (:meth:`wmr_gym.plants.PlantStep.packed`; the paper's: [exp(a h) (4), phi (4), B row-major
    (16), h, h^2 / 2]); actuation (n, 8) [limits (4), disturbance (4)]; noise (n, T, 7)
    or None; dt; max_control; max_position_error; runaway (n, 2) the runaway rule's bounds on |V| and
    |omega| (:meth:`wmr_gym.config.SimConfig.runaway_bounds`).
    """

    refs: np.ndarray
    task_index: np.ndarray
    run_steps: np.ndarray
    duration: np.ndarray
    t: np.ndarray
    pose0: np.ndarray
    x0: np.ndarray
    plant: np.ndarray
    actuation: np.ndarray
    noise: np.ndarray | None
    dt: float
    max_control: float
    max_position_error: float
    runaway: np.ndarray

    @cached_property
    def kernel_arrays(self) -> tuple:
        """The packed, checked arrays the kernel takes (built once; a cached batch reuses them)."""
        return _pack(self)


@dataclass(frozen=True)
class LoopOutputs:
    """Per-run accumulators: sq (n, 3) sums of squared errors, effort (n,) sum |u|^2,
    peak_u (n, 4), peak_x (n, 2) (|V|, |omega|), alive (n,) bool, t_div (n,), rec (n, T, 16) or None."""

    sq: np.ndarray
    effort: np.ndarray
    peak_u: np.ndarray
    peak_x: np.ndarray
    alive: np.ndarray
    t_div: np.ndarray
    rec: np.ndarray | None


@kernel(inline="always")
def _wrap(a):
    """wrap_angle of :mod:`wmr_gym.tracking_errors`, bit for bit; the modulo only when a is out of range."""
    y = a + math.pi
    if 0.0 <= y < 2.0 * math.pi:
        return y - math.pi
    return y % (2.0 * math.pi) - math.pi


@kernel
def _run_one(i, kin, dyn, adv, kin_p, kin_s, dyn_p, dyn_s, refs, ints, reals, scal, plant, act, noise, acc, rec):
    """Run i, all its samples. ``ints``, ``reals`` and ``scal`` are laid out as :mod:`wmr_gym.loops.layout`'s
    ``INT_*``, ``REAL_*`` and ``SCAL_*`` say. With ``SCAL_PAPER_PLANT`` set, the paper's plant step is called
    directly (inlined) rather than through ``adv``, the first-class step another plant model gives; with
    ``SCAL_PAPER_LAWS`` set, the paper's law pair (FOPID kinematics, LQR dynamics) is called directly too
    (8-11 % of an episode, the same arithmetic)."""
    dt, max_control, bound2 = scal[SCAL_DT], scal[SCAL_MAX_CONTROL], scal[SCAL_BOUND2]
    paper_plant, paper_laws = scal[SCAL_PAPER_PLANT] != 0.0, scal[SCAL_PAPER_LAWS] != 0.0
    task, run_steps, n_loop = ints[i, INT_TASK], ints[i, INT_RUN_STEPS], ints[i, INT_LOOP]
    noisy = noise.shape[1] > 0
    recording = rec.shape[1] > 0
    pk, sk, pd, sd = kin_p[i], kin_s[i], dyn_p[i], dyn_s[i]
    pl, ac, out = plant[i], act[i], acc[i]
    pose = np.empty(3)
    x = np.empty(4)
    mpose = np.empty(3)
    mx = np.empty(4)
    err = np.empty(3)
    cmd = np.empty(2)
    u = np.empty(4)
    bu = np.empty(4)
    for j in range(3):
        pose[j] = reals[i, REAL_POSE0 + j]
    for j in range(4):
        x[j] = reals[i, REAL_X0 + j]
    alive = True
    t_div = reals[i, REAL_DURATION]
    for k in range(n_loop):
        ref = refs[task, k]
        ex = ref[0] - pose[0]
        ey = ref[1] - pose[1]
        eth = _wrap(ref[2] - pose[2])
        if noisy:
            nz = noise[i, k]
            for j in range(3):
                mpose[j] = pose[j] + nz[j]
            for j in range(4):
                mx[j] = x[j] + nz[3 + j]
            cx = ref[0] - mpose[0]
            cy = ref[1] - mpose[1]
            cth = _wrap(ref[2] - mpose[2])
        else:
            for j in range(3):
                mpose[j] = pose[j]
            for j in range(4):
                mx[j] = x[j]
            cx, cy, cth = ex, ey, eth
        c, s = math.cos(mpose[2]), math.sin(mpose[2])
        err[0] = c * cx + s * cy
        err[1] = c * cy - s * cx
        err[2] = cth
        if paper_laws:  # the registered pair, called directly (not through a pointer), like the plant step
            direct_kin(pk, sk, err, ref, cmd)
            direct_dyn(pd, sd, cmd, mx, u)
        else:
            kin(pk, sk, err, ref, cmd)
            dyn(pd, sd, cmd, mx, u)
        scored = k < run_steps
        if alive and scored:
            bad = not (ex * ex + ey * ey <= bound2)
            if not (abs(x[0]) <= reals[i, REAL_RUNAWAY] and abs(x[1]) <= reals[i, REAL_RUNAWAY + 1]):  # runaway
                bad = True
            for j in range(4):
                if not (abs(u[j]) <= max_control):
                    bad = True
            if bad:
                alive = False
                t_div = k * dt
        for j in range(4):
            v = u[j] if alive else 0.0
            lim = ac[j]
            if v > lim:
                v = lim
            elif v < -lim:
                v = -lim
            u[j] = v + ac[4 + j]
        if alive and scored:
            out[ACC_SQ] += ex * ex
            out[ACC_SQ + 1] += ey * ey
            out[ACC_SQ + 2] += eth * eth
            out[ACC_EFFORT] += u[0] * u[0] + u[1] * u[1] + u[2] * u[2] + u[3] * u[3]
            for j in range(4):
                out[ACC_PEAK_U + j] = max(out[ACC_PEAK_U + j], abs(u[j]))
            out[ACC_PEAK_X] = max(out[ACC_PEAK_X], abs(x[0]))
            out[ACC_PEAK_X + 1] = max(out[ACC_PEAK_X + 1], abs(x[1]))
        if recording:
            row = rec[i, k]
            row[REC_POSE], row[REC_POSE + 1], row[REC_POSE + 2] = pose[0], pose[1], pose[2]
            row[REC_ERRORS], row[REC_ERRORS + 1], row[REC_ERRORS + 2] = ex, ey, eth
            for j in range(4):
                row[REC_STATE + j] = x[j]
            row[REC_COMMAND], row[REC_COMMAND + 1] = cmd[0], cmd[1]
            for j in range(4):
                row[REC_INPUTS + j] = u[j]
        if not alive:
            if recording:
                for kk in range(k + 1, rec.shape[1]):
                    rec[i, kk, :] = rec[i, k, :]
            break
        if paper_plant:  # the plant model's step over the period, in place
            direct_adv(pl, u, pose, x, bu)
        else:
            adv(pl, u, pose, x, bu)
    out[ACC_ALIVE] = 1.0 if alive else 0.0
    out[ACC_T_DIV] = t_div


#: The kernels :func:`_run_one` calls directly in place of a first-class argument (when ``scal`` says the
#: plant or the law pair is the paper's), by that argument's name: the complex twins call the triple's own
#: twins there (:mod:`wmr_gym.gradients.complex_step`).
DIRECT_CALLS = {"direct_kin": "kin", "direct_dyn": "dyn", "direct_adv": "adv"}

#: The direct callees, bound from :mod:`wmr_gym.loops.fast_path` before the loop compiles (:func:`_bind`):
#: numba reads a global's value when it compiles the function that names it.
direct_kin = direct_dyn = direct_adv = None


def _bind() -> dict:
    """Bind the registered direct calls to this module's globals (once they are registered); return them."""
    calls = direct_calls()
    globals().update({name: calls[role] for name, role in DIRECT_CALLS.items()})
    return calls


def _loop_body(kin, dyn, adv, kin_p, kin_s, dyn_p, dyn_s, refs, ints, reals, scal, plant, act, noise, acc, rec):
    for i in range(kin_p.shape[0]):
        _run_one(i, kin, dyn, adv, kin_p, kin_s, dyn_p, dyn_s, refs, ints, reals, scal, plant, act, noise, acc, rec)


def _loop_body_parallel(
    kin, dyn, adv, kin_p, kin_s, dyn_p, dyn_s, refs, ints, reals, scal, plant, act, noise, acc, rec
):
    for i in prange(kin_p.shape[0]):
        _run_one(i, kin, dyn, adv, kin_p, kin_s, dyn_p, dyn_s, refs, ints, reals, scal, plant, act, noise, acc, rec)


_LOOPS: dict[bool, object] = {}
_LOCK = threading.Lock()


def _law_signature():
    """``step(params_row, state_row, inp, aux, out)``: every law's compiled signature."""
    from numba import types

    f1 = types.float64[::1]
    return types.void(f1, f1, f1, f1, f1)


def _signature():
    from numba import types

    f1, f2, f3 = types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
    law = types.FunctionType(_law_signature())
    return types.void(law, law, law, f2, f2, f2, f2, f3, types.int64[:, ::1], f2, f1, f2, f2, f3, f2, f3)


def _loop(parallel: bool):
    """The loop kernel (serial or over threads), compiled or loaded from the cache on first use."""
    fn = _LOOPS.get(parallel)
    if fn is not None:
        return fn
    with _LOCK:
        if parallel not in _LOOPS:
            _bind()
            body = _loop_body_parallel if parallel else _loop_body
            _LOOPS[parallel] = compile_function(body, _signature(), parallel=parallel)
    return _LOOPS[parallel]


_READY_LAWS: dict[int, object] = {}


def _law(step):
    """A law's step as a first-class function of the law signature, ready to pass to the loop.

    Compiled (or loaded from the disk cache) once; the object handed to the kernel
    carries the function's address (numba's wrapper-address protocol), which
    costs a few microseconds a call instead of a signature lookup.
    """
    ready = _READY_LAWS.get(id(step))
    if ready is not None:
        return ready
    if not hasattr(step, "compile"):
        raise TypeError(f"{step!r} is not a compiled kernel (decorate it with wmr_gym.jit.kernel)")
    _READY_LAWS[id(step)] = ready = _law_class()(step)  # module-level functions live as long as the process
    return ready


_LAW_CLASS = None


def _law_class():
    """A first-class law: numba's wrapper-address protocol, with its numba type computed once."""
    global _LAW_CLASS
    if _LAW_CLASS is not None:
        return _LAW_CLASS
    from numba import types
    from numba.core.types import WrapperAddressProtocol
    from numba.experimental.function_type import _get_wrapper_address
    from numba.extending import typeof_impl

    signature = _law_signature()
    function_type = types.FunctionType(signature)

    class CompiledLaw(WrapperAddressProtocol):
        def __init__(self, step) -> None:
            step.compile(signature)
            self.step = step  # keeps the compiled code alive
            self.address = _get_wrapper_address(step, signature)

        def __wrapper_address__(self) -> int:
            return self.address

        def signature(self):
            return signature

    @typeof_impl.register(CompiledLaw)
    def _typeof_law(val, c):
        return function_type

    _LAW_CLASS = CompiledLaw
    return CompiledLaw


def loop_scalars(scal: np.ndarray, advance, kin_step=None, dyn_step=None) -> np.ndarray:
    """The kernel's scalars for the plant step ``advance`` (None: the paper's) and the law steps: the last two
    entries say whether the plant and the law pair are the paper's (then called directly, not through a pointer)."""
    calls = direct_calls()
    paper_plant = advance is None or advance is calls["adv"]
    paper_laws = kin_step is calls["kin"] and dyn_step is calls["dyn"]
    if paper_plant and not paper_laws:
        return scal
    out = scal.copy()
    out[SCAL_PAPER_PLANT] = 1.0 if paper_plant else 0.0  # another plant model: its step through ``adv``
    out[SCAL_PAPER_LAWS] = 1.0 if paper_laws else 0.0
    return out


def _check(name: str, arr: np.ndarray, shape: tuple, dtype=np.float64) -> np.ndarray:
    a = np.ascontiguousarray(arr, dtype=dtype)
    if a.shape != shape:
        raise ValueError(f"compiled loop: {name} must have shape {shape}, got {a.shape}")
    return a


def _pack(inputs: LoopInputs) -> tuple:
    """The kernel's arrays (refs, ints, reals, scal, plant, act, noise), every shape and dtype checked."""
    n = inputs.pose0.shape[0]
    n_tasks, n_steps = inputs.refs.shape[0], inputs.t.shape[0]
    refs = _check("refs", inputs.refs, (n_tasks, n_steps, REF_WIDTH))
    if not refs.flags.writeable:  # cached samples are read-only; the kernel's type is a plain array
        refs = refs.copy()
    task_index = np.asarray(inputs.task_index)
    if task_index.shape != (n,) or np.any(task_index < 0) or np.any(task_index >= n_tasks):
        raise ValueError(f"compiled loop: task_index must be ({n},) in [0, {n_tasks}), got {task_index!r}")
    run_steps = np.asarray(inputs.run_steps)
    if run_steps.shape != (n,) or np.any(run_steps < 1) or np.any(run_steps > n_steps):
        raise ValueError(f"compiled loop: run_steps must be ({n},) in [1, {n_steps}]")
    ints = np.empty((n, INT_WIDTH), dtype=np.int64)
    ints[:, INT_TASK] = task_index
    ints[:, INT_RUN_STEPS] = run_steps
    ints[:, INT_LOOP] = run_steps
    reals = np.empty((n, REAL_WIDTH))
    reals[:, REAL_DURATION] = _check("duration", inputs.duration, (n,))
    reals[:, REAL_POSE0 : REAL_POSE0 + 3] = _check("pose0", inputs.pose0, (n, 3))
    reals[:, REAL_X0 : REAL_X0 + 4] = _check("x0", inputs.x0, (n, 4))
    reals[:, REAL_RUNAWAY : REAL_RUNAWAY + 2] = _check("runaway", inputs.runaway, (n, 2))
    scal = np.zeros(SCAL_WIDTH)
    scal[[SCAL_DT, SCAL_MAX_CONTROL, SCAL_BOUND2]] = inputs.dt, inputs.max_control, inputs.max_position_error**2
    scal[SCAL_PAPER_PLANT] = 1.0
    plant = np.ascontiguousarray(inputs.plant, dtype=np.float64)
    if plant.ndim != 2 or plant.shape[0] != n:
        raise ValueError(f"compiled loop: plant must have shape ({n}, P), got {plant.shape}")
    act = _check("actuation", inputs.actuation, (n, 8))
    noise = np.zeros((n, 0, 7)) if inputs.noise is None else _check("noise", inputs.noise, (n, n_steps, 7))
    return refs, ints, reals, scal, plant, act, noise


_TAILED: dict = {}


def with_tail_rows(refs: np.ndarray, memory: tuple[float, float] | None) -> np.ndarray:
    """``refs`` (n_tasks, T, W) with the tail rows of ``memory`` (h, horizon) appended to every task's samples
    (:func:`wmr_gym.fractional.tail_table`), or ``refs`` itself for None; kept while ``refs`` lives (a cached
    batch's references are widened once)."""
    if memory is None:
        return refs
    key = (id(refs), memory)
    hit = _TAILED.get(key)
    if hit is not None and hit[0]() is refs:
        return hit[1]
    table = tail_table(memory[0], memory[1], refs.shape[1])
    out = np.empty(refs.shape[:2] + (refs.shape[2] + table.shape[1],))
    out[:, :, : refs.shape[2]] = refs
    out[:, :, refs.shape[2] :] = table
    _TAILED[key] = (weakref.ref(refs, lambda _, key=key: _TAILED.pop(key, None)), out)
    return out


def run_loop(kin: LawKernel, dyn: LawKernel, inputs: LoopInputs, *, record: bool, advance=None) -> LoopOutputs:
    """Run the compiled loop for one batch; every array is checked before entering compiled code.

    ``advance`` is the plant model's compiled step (default: the paper's, eq. 22), which reads
    the rows of ``inputs.plant``.

    Raises :class:`RuntimeError` if the kernel cannot be built (the caller falls back to numpy).
    """
    refs, ints, reals, scal, plant, act, noise = inputs.kernel_arrays
    refs = with_tail_rows(refs, kin.tail_memory)
    n, n_steps = ints.shape[0], refs.shape[1]
    for name, law in (("kinematic", kin), ("dynamic", dyn)):
        if law.params.shape[0] != n:
            raise ValueError(f"compiled loop: the {name} law has {law.params.shape[0]} rows for {n} runs")
    scal = loop_scalars(scal, advance, kin.step, dyn.step)
    if record:
        ints = ints.copy()
        ints[:, INT_LOOP] = n_steps  # simulate every sample (past a run's own end too) for the traces
    acc = np.zeros((n, ACC_WIDTH))
    rec = np.zeros((n, n_steps if record else 0, REC_WIDTH))
    kin_s, dyn_s = kin.state.copy(), dyn.state.copy()
    try:
        # the laws first, for their first-class signature, so that this is what the disk cache keeps of them:
        # compiled first as the loop's direct callees (the paper's pair), a second process would miss it
        kin_step, dyn_step = _law(kin.step), _law(dyn.step)
        plant_step = _law(direct_calls()["adv"] if advance is None else advance)
        loop = _loop(n >= PARALLEL_MIN_RUNS)
    except Exception as exc:  # numba present but failing: one warning, then the numpy path
        disable_compiled(f"{type(exc).__name__}: {exc}")
        raise RuntimeError("compiled loop unavailable") from exc
    args = (
        kin_step,
        dyn_step,
        plant_step,
        kin.params,
        kin_s,
        dyn.params,
        dyn_s,
        refs,
        ints,
        reals,
        scal,
        plant,
        act,
        noise,
    )
    if n >= PARALLEL_MIN_RUNS:  # dynamic scheduling, a few runs at a time: diverged runs end early
        import numba

        with numba.parallel_chunksize(PARALLEL_CHUNK):
            loop(*args, acc, rec)
    else:
        loop(*args, acc, rec)
    return outputs_from_accumulators(acc, rec if record else None)


def outputs_from_accumulators(acc: np.ndarray, rec: np.ndarray | None = None) -> LoopOutputs:
    """The :class:`LoopOutputs` of the loop's accumulator rows (n, ACC_WIDTH) (:mod:`wmr_gym.loops.layout`)."""
    return LoopOutputs(
        sq=acc[:, ACC_SQ : ACC_SQ + 3],
        effort=acc[:, ACC_EFFORT],
        peak_u=acc[:, ACC_PEAK_U : ACC_PEAK_U + 4],
        peak_x=acc[:, ACC_PEAK_X : ACC_PEAK_X + 2],
        alive=acc[:, ACC_ALIVE] != 0.0,
        t_div=acc[:, ACC_T_DIV].copy(),
        rec=rec,
    )
