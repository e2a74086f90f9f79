"""MPPI, sampling MPC after ROS 2 Nav2's ``nav2_mppi_controller``, as a kinematic law on a velocity loop.

Model predictive path integral control (Williams et al., "Information theoretic MPC for model-based
reinforcement learning", ICRA 2017) plans the body speeds u_j = (v_j, omega_j) over ``horizon`` model
steps of ``model_dt``. At every control sample it

1. draws ``samples`` perturbed sequences u_j + eps_j, eps ~ N(0, diag(vx_std^2, wz_std^2)), clipped to
   the speed box and to the acceleration limits (Nav2's ``vx_min/vx_max/wz_max``, ``ax_max/az_max``);
2. rolls each out on the differential drive's kinematics from the measured pose,
   theta_{j+1} = theta_j + omega_j dt_m, X_{j+1} = X_j + v_j cos(theta_j) dt_m, Y likewise (Nav2's
   ``DiffDrive`` motion model);
3. scores it, S = sum_j w_position |p_{j+1} - p_ref|^2 + w_heading wrap(theta_{j+1} - theta_ref)^2
   + gamma (v_j eps_v / vx_std^2 + omega_j eps_w / wz_std^2): the timed reference's position and
   heading at the same instant (this simulator's task stands for Nav2's path critics) and the
   information-theoretic control cost with Nav2's ``gamma``;
4. moves the plan to the softmax-weighted mean, u_j += sum_k w_k eps_kj with
   w_k = exp(-(S_k - min S) / temperature) / eta, and commands (V_c, omega_c) = u_0, clipped to the
   box, to the velocity loop, as Nav2's ``cmd_vel`` goes to a robot base.

The plan is shifted one model step every ``model_dt`` (every ``stride`` control samples) and starts
from the reference's own speeds. The noise is counter-based (SplitMix64 of the seed, the control
sample, the sample and the step, then Box-Muller), so a run is reproducible from
:attr:`MPPISettings.seed` alone and the numpy law and the compiled kernel draw the same numbers. The numpy
law computes what the kernel does to the bit: libm's log and exp (:mod:`wmr_gym.libm`; numpy's own differ on
some CPUs), the kernel's association of each product, and the samples' sums in the samples' order.

The tunable parameters are :data:`MPPI_PARAMS` (Nav2's defaults where Nav2 has one); the samples, the
horizon, the model step and the limits are :class:`MPPISettings` (frozen). Nav2's ``model_dt`` of
0.05 s is not a multiple of the 20 ms control period, so the default model step is 2 periods
(0.04 s) and the horizon 56 of them (2.24 s). The reference ahead comes from the loop
(:meth:`MPPIController.preview`), held at its last sample past the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import wmr_gym.libm as libm
from wmr_gym.controllers.base import CascadeController, KinematicLaw, LawKernel
from wmr_gym.jit import compile_function, kernel

__all__ = [
    "MPPI_PARAMS",
    "MPPI_DEFAULT",
    "MPPI_BOUNDS",
    "MPPISettings",
    "MPPIKinematics",
    "MPPIController",
    "mppi_step",
    "mppi_step_parallel",
    "normal_parts",
    "standard_normals",
]

#: The tunable parameters: Nav2's temperature, gamma, vx_std and wz_std, and the tracking critics' weights.
MPPI_PARAMS = ("temperature", "gamma", "vx_std", "wz_std", "w_position", "w_heading")
MPPI_DEFAULT = (0.3, 0.015, 0.2, 0.4, 50.0, 2.0)
MPPI_BOUNDS = ((1e-3, 10.0), (1e-4, 1.0), (0.01, 1.0), (0.01, 2.0), (0.1, 1e4), (1e-3, 1e3))

# the packed row: tuned parameters, settings, then the reference table (n_ref x 5)
_P_SAMPLES, _P_HORIZON, _P_STRIDE, _P_SEED = 6, 7, 8, 9
_P_VMIN, _P_VMAX, _P_WMAX, _P_AX, _P_AZ, _P_MDT, _P_NREF, _P_REF = 10, 11, 12, 13, 14, 15, 16, 17
# the state row: control sample k, last command (v, omega), then the plan (horizon x 2)
_S_K, _S_V, _S_W, _S_PLAN = 0, 1, 2, 3

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_SH30, _SH27, _SH31, _SH11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_TWO53 = 2.0**-53


@dataclass(frozen=True)
class MPPISettings:
    """What is fixed for an MPPI: the samples, the horizon, the model step, the limits and the noise seed.

    ``samples`` (Nav2's ``batch_size``, 1,000) and ``horizon`` (``time_steps``, 56) are integers >= 1;
    ``stride`` is the model step in control periods (``model_dt`` = stride x dt). The speed box and the
    acceleration limits are Nav2's defaults (m/s, rad/s, m/s^2, rad/s^2).
    """

    samples: int = 1000
    horizon: int = 56
    stride: int = 2
    vx_min: float = -0.35
    vx_max: float = 0.5
    wz_max: float = 1.9
    ax_max: float = 3.0
    az_max: float = 3.5
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("samples", "horizon", "stride"):
            v = getattr(self, name)
            if not isinstance(v, int | np.integer) or isinstance(v, bool) or v < 1:
                raise ValueError(f"MPPI {name} must be an integer >= 1, got {v!r}")
        if not isinstance(self.seed, int | np.integer) or isinstance(self.seed, bool) or not 0 <= self.seed < 2**53:
            raise ValueError(f"MPPI seed must be an integer in [0, 2**53), got {self.seed!r}")
        for name in ("vx_max", "wz_max", "ax_max", "az_max"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"MPPI {name} must be finite and > 0, got {v!r}")
        if not (math.isfinite(self.vx_min) and self.vx_min < self.vx_max):
            raise ValueError(f"MPPI vx_min must be finite and < vx_max = {self.vx_max}, got {self.vx_min!r}")


# ---------------------------------------------------------------------------------------------- the noise


def _splitmix_np(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        z = x + _GOLDEN
        z = (z ^ (z >> _SH30)) * _MIX1
        z = (z ^ (z >> _SH27)) * _MIX2
        return z ^ (z >> _SH31)


def normal_parts(seed: int, k: int, samples: int, horizon: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Box-Muller parts of control sample ``k``'s normals: the radius r and cos, sin of the angle, each
    (samples, horizon), with libm's log (:mod:`wmr_gym.libm`), as the kernel computes them (a normal is r cos or
    r sin; the law scales r first, as the kernel does, so that both round alike)."""
    key = _splitmix_np(np.array([seed], dtype=np.uint64))[0] ^ _splitmix_np(np.array([k], dtype=np.uint64))[0]
    idx = np.arange(samples * horizon, dtype=np.uint64) * np.uint64(2)
    with np.errstate(over="ignore"):
        u1 = ((_splitmix_np(key + idx) >> _SH11).astype(np.float64) + 0.5) * _TWO53
        u2 = ((_splitmix_np(key + idx + np.uint64(1)) >> _SH11).astype(np.float64) + 0.5) * _TWO53
    r = np.sqrt(-2.0 * libm.log(u1))
    angle = (2.0 * np.pi) * u2
    shape = (samples, horizon)
    return r.reshape(shape), np.cos(angle).reshape(shape), np.sin(angle).reshape(shape)


def standard_normals(seed: int, k: int, samples: int, horizon: int) -> np.ndarray:
    """The (samples, horizon, 2) standard normals of control sample ``k`` (numpy; the kernel draws the same)."""
    r, c, s = normal_parts(seed, k, samples, horizon)
    return np.stack([r * c, r * s], axis=-1)


@kernel
def _splitmix(x):
    z = x + _GOLDEN
    z = (z ^ (z >> _SH30)) * _MIX1
    z = (z ^ (z >> _SH27)) * _MIX2
    return z ^ (z >> _SH31)


@kernel
def _step_key(p, k):
    return _splitmix(np.uint64(int(p[_P_SEED]))) ^ _splitmix(np.uint64(k))


# ------------------------------------------------------------------------------------------ compiled law


@kernel
def _pose(err, ref):
    """The measured pose from the robot-frame errors and the reference: p = p_ref - R(theta) [e1, e2]."""
    th = ref[2] - err[2]
    c, s = math.cos(th), math.sin(th)
    return ref[0] - (c * err[0] - s * err[1]), ref[1] - (s * err[0] + c * err[1]), th


@kernel
def _rollouts(p, s, x0, y0, th0, key, lo, hi, costs, eps):
    """Costs[lo:hi] and the clipped perturbations eps[lo:hi] (samples, horizon, 2) of one control sample."""
    gamma, sv, sw, wp, wh = p[1], p[2], p[3], p[4], p[5]
    horizon, stride, n_ref, mdt = int(p[_P_HORIZON]), int(p[_P_STRIDE]), int(p[_P_NREF]), p[_P_MDT]
    vmin, vmax, wmax, dv, dw = p[_P_VMIN], p[_P_VMAX], p[_P_WMAX], p[_P_AX] * mdt, p[_P_AZ] * mdt
    k = int(s[_S_K])
    two_pi = 2.0 * math.pi
    for i in range(lo, hi):
        x, y, th, v_prev, w_prev, total = x0, y0, th0, s[_S_V], s[_S_W], 0.0
        for j in range(horizon):
            idx = np.uint64(2 * (i * horizon + j))
            u1 = (np.float64(_splitmix(key + idx) >> _SH11) + 0.5) * _TWO53
            u2 = (np.float64(_splitmix(key + idx + np.uint64(1)) >> _SH11) + 0.5) * _TWO53
            r = math.sqrt(-2.0 * math.log(u1))
            v_nom, w_nom = s[_S_PLAN + 2 * j], s[_S_PLAN + 2 * j + 1]
            v = min(max(v_nom + sv * r * math.cos(two_pi * u2), vmin, v_prev - dv), vmax, v_prev + dv)
            w = min(max(w_nom + sw * r * math.sin(two_pi * u2), -wmax, w_prev - dw), wmax, w_prev + dw)
            ev, ew = v - v_nom, w - w_nom
            eps[i, j, 0], eps[i, j, 1] = ev, ew
            x += v * math.cos(th) * mdt
            y += v * math.sin(th) * mdt
            th += w * mdt
            q = _P_REF + 5 * min(k + (j + 1) * stride, n_ref - 1)
            dth = th - p[q + 2]
            dth -= two_pi * math.floor(dth / two_pi + 0.5)
            total += wp * ((x - p[q]) ** 2 + (y - p[q + 1]) ** 2) + wh * dth * dth
            total += gamma * (v_nom * ev / (sv * sv) + w_nom * ew / (sw * sw))
            v_prev, w_prev = v, w
        costs[i] = total


@kernel
def _update(p, s, costs, eps, out):
    """The softmax-weighted plan, the command u_0 (clipped to the box), and the plan's shift."""
    temperature, horizon, stride = p[0], int(p[_P_HORIZON]), int(p[_P_STRIDE])
    best = costs.min()
    step = np.zeros(2 * horizon)
    eta = 0.0
    for i in range(costs.size):
        w = math.exp(-(costs[i] - best) / temperature)
        eta += w
        for j in range(horizon):
            step[2 * j] += w * eps[i, j, 0]
            step[2 * j + 1] += w * eps[i, j, 1]
    for m in range(2 * horizon):
        s[_S_PLAN + m] += step[m] / eta
    v = min(max(s[_S_PLAN], p[_P_VMIN]), p[_P_VMAX])
    w = min(max(s[_S_PLAN + 1], -p[_P_WMAX]), p[_P_WMAX])
    out[0], out[1] = v, w
    s[_S_V], s[_S_W] = v, w
    k = int(s[_S_K]) + 1
    s[_S_K] = k
    if k % stride == 0:
        for j in range(horizon - 1):
            s[_S_PLAN + 2 * j] = s[_S_PLAN + 2 * j + 2]
            s[_S_PLAN + 2 * j + 1] = s[_S_PLAN + 2 * j + 3]


@kernel
def mppi_step(p, s, err, ref, out):
    """One control sample of one run's MPPI, all samples on this thread (the law's compiled kernel)."""
    x0, y0, th0 = _pose(err, ref)
    n, horizon = int(p[_P_SAMPLES]), int(p[_P_HORIZON])
    costs, eps = np.empty(n), np.empty((n, horizon, 2))
    _rollouts(p, s, x0, y0, th0, _step_key(p, int(s[_S_K])), 0, n, costs, eps)
    _update(p, s, costs, eps, out)


def _mppi_step_parallel(p, s, err, ref, out, chunks):
    x0, y0, th0 = _pose(err, ref)
    n, horizon = int(p[_P_SAMPLES]), int(p[_P_HORIZON])
    costs, eps = np.empty(n), np.empty((n, horizon, 2))
    key = _step_key(p, int(s[_S_K]))
    size = (n + chunks - 1) // chunks
    for c in _prange(chunks):
        _rollouts(p, s, x0, y0, th0, key, c * size, min(n, (c + 1) * size), costs, eps)
    _update(p, s, costs, eps, out)


try:  # the samples of one control sample across numba's threads: one robot's MPPI on all its cores
    from numba import prange as _prange

    mppi_step_parallel = compile_function(_mppi_step_parallel, parallel=True)
except ImportError:  # pragma: no cover - without numba the numpy law runs
    _prange = range
    mppi_step_parallel = _mppi_step_parallel


# ------------------------------------------------------------------------------------------------ the law


class MPPIKinematics(KinematicLaw):
    """MPPI on the reference ahead (module docstring); the loop hands the reference over with :meth:`preview`.

    Parameters
    ----------
    params : ndarray (n, 6)
        :data:`MPPI_PARAMS` per run.
    settings : MPPISettings
    """

    def __init__(self, params: np.ndarray, settings: MPPISettings | None = None) -> None:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != len(MPPI_PARAMS):
            raise ValueError(f"MPPI params must have shape (n, {len(MPPI_PARAMS)}), got {p.shape}")
        if not np.all(np.isfinite(p)) or np.any(p[:, [0, 2, 3]] <= 0) or np.any(p[:, [1, 4, 5]] < 0):
            raise ValueError("MPPI temperature, vx_std and wz_std must be > 0, gamma and the weights >= 0")
        self.p, self.settings = p, settings or MPPISettings()
        self._refs: np.ndarray | None = None
        self._dt, self._state = 0.0, None

    def preview(self, refs: np.ndarray) -> None:
        """The reference samples of the whole episode, (T, 5) or (T, n, 5)."""
        r = np.asarray(refs, dtype=float)
        self._refs = np.repeat(r[:, None, :], self.p.shape[0], axis=1) if r.ndim == 2 else r

    def _rows(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        if self._refs is None:
            raise RuntimeError("MPPI needs the reference ahead: call preview(refs) before the episode")
        st, n = self.settings, self.p.shape[0]
        fixed = [st.samples, st.horizon, st.stride, st.seed, st.vx_min, st.vx_max, st.wz_max, st.ax_max,
                 st.az_max, st.stride * dt, self._refs.shape[0]]  # fmt: skip
        table = np.transpose(self._refs, (1, 0, 2)).reshape(n, -1)
        params = np.concatenate([self.p, np.tile(fixed, (n, 1)), table], axis=1)
        ahead = np.minimum(np.arange(st.horizon) * st.stride, self._refs.shape[0] - 1)
        plan = np.transpose(self._refs[ahead][:, :, 3:5], (1, 0, 2)).reshape(n, -1)  # the reference's speeds
        state = np.concatenate([np.zeros((n, 1)), plan[:, :2], plan], axis=1)
        return params, state

    def reset(self, *, dt: float, horizon: float, n_runs: int) -> None:
        self._dt, self._state = dt, None

    def kernel(self, *, dt: float, horizon: float, n_runs: int) -> LawKernel:
        params, state = self._rows(dt)
        return LawKernel(mppi_step, params, state)

    def __call__(self, err: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """The numpy law: the same algorithm, vectorised over the samples, one run at a time."""
        if self._state is None:
            self._params, self._state = self._rows(self._dt)
        refs = np.broadcast_to(np.asarray(ref, dtype=float), (err.shape[0], 5))
        out = np.empty((err.shape[0], 2))
        for i in range(err.shape[0]):
            out[i] = _numpy_step(self._params[i], self._state[i], err[i], refs[i], self.settings)
        return out


def _numpy_step(p: np.ndarray, s: np.ndarray, err: np.ndarray, ref: np.ndarray, st: MPPISettings) -> np.ndarray:
    """One control sample of one run, vectorised over the samples (updates the state row ``s`` in place)."""
    temperature, gamma, sv, sw, wp, wh = p[:6]
    horizon, stride, mdt, n_ref = st.horizon, st.stride, p[_P_MDT], int(p[_P_NREF])
    table = p[_P_REF:].reshape(n_ref, 5)
    k = int(s[_S_K])
    th = ref[2] - err[2]
    c, sn = np.cos(th), np.sin(th)
    x = np.full(st.samples, ref[0] - (c * err[0] - sn * err[1]))
    y = np.full(st.samples, ref[1] - (sn * err[0] + c * err[1]))
    th = np.full(st.samples, th)
    plan = s[_S_PLAN:].reshape(horizon, 2)
    radius, cosine, sine = normal_parts(st.seed, k, st.samples, horizon)
    eps = np.empty((st.samples, horizon, 2))
    v_prev, w_prev = np.full(st.samples, s[_S_V]), np.full(st.samples, s[_S_W])
    dv, dw = st.ax_max * mdt, st.az_max * mdt
    total = np.zeros(st.samples)
    for j in range(horizon):
        v = np.minimum(np.minimum(np.maximum(np.maximum(plan[j, 0] + sv * radius[:, j] * cosine[:, j], st.vx_min),
                                             v_prev - dv), st.vx_max), v_prev + dv)  # fmt: skip
        w = np.minimum(np.minimum(np.maximum(np.maximum(plan[j, 1] + sw * radius[:, j] * sine[:, j], -st.wz_max),
                                             w_prev - dw), st.wz_max), w_prev + dw)  # fmt: skip
        eps[:, j, 0], eps[:, j, 1] = v - plan[j, 0], w - plan[j, 1]
        x = x + v * np.cos(th) * mdt
        y = y + v * np.sin(th) * mdt
        th = th + w * mdt
        target = table[min(k + (j + 1) * stride, n_ref - 1)]
        dth = th - target[2]
        dth = dth - 2.0 * np.pi * np.floor(dth / (2.0 * np.pi) + 0.5)
        total = total + (wp * ((x - target[0]) ** 2 + (y - target[1]) ** 2) + wh * dth * dth)
        total = total + gamma * (plan[j, 0] * eps[:, j, 0] / (sv * sv) + plan[j, 1] * eps[:, j, 1] / (sw * sw))
        v_prev, w_prev = v, w
    # libm's exp and sums in the samples' order (a running sum's last term), as the kernel's loop adds them
    weights = libm.exp(-(total - total.min()) / temperature)
    plan += np.cumsum(weights[:, None, None] * eps, axis=0)[-1] / np.cumsum(weights)[-1]
    command = np.array([min(max(plan[0, 0], st.vx_min), st.vx_max), min(max(plan[0, 1], -st.wz_max), st.wz_max)])
    s[_S_V], s[_S_W] = command
    s[_S_K] = k + 1
    if (k + 1) % stride == 0:
        plan[:-1] = plan[1:].copy()
    return command


class MPPIController(CascadeController):
    """MPPI's commands on a velocity loop; it passes the reference ahead (:meth:`preview`) to the law."""

    def preview(self, refs: np.ndarray) -> None:
        self.kinematic.preview(refs)
