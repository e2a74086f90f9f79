"""The LQR dynamic loop with feed-forward (paper eqs. 26-29, docs/design.md#the-hybrid-controller), designed on eq. 22
or on the two-motor robot (:attr:`~wmr_gym.config.ControllerConfig.lqr_model`, docs/design.md#the-lqr-on-two-motors)."""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams
from wmr_gym.controllers.base import DynamicLaw, LawKernel
from wmr_gym.jit import fixed, kernel
from wmr_gym.lqr import lqr_gain_tangents, lqr_gains
from wmr_gym.model import InverseDynamics, inverse_dynamics_step, wheel_speed_pair, wheel_speeds

__all__ = ["LQRDynamics", "NoSlipInverse", "design_inverse", "dlqr_gain_tangents", "dlqr_gains", "lqr_dynamics_step"]


class NoSlipInverse(InverseDynamics):
    """The input that gives wanted body accelerations on the two-motor robot, in eq. 22's four-input layout.

    The no-slip robot (:mod:`wmr_gym.plants.physical`) is ``[Vdot, omegadot] = a [V, omega] + G [tau_L, tau_R]``:
    its design matrices (:attr:`matrices`) are that 2 x 2 ``(diag(a), G)``. Its inverse, ``tau = G^-1 (xdot -
    a x)`` on the body rows, is packed as eq. 22's (:meth:`packed`: the wheel rows' A and every force column of
    B^-T are 0), so the compiled LQR step runs it unchanged and commands no body force.
    """

    def __init__(self, robot: RobotParams, wheel_inertia: float) -> None:
        from wmr_gym.plants.physical import PhysicalParams, body_matrices

        a, g = body_matrices(robot, PhysicalParams(wheel_inertia=wheel_inertia))
        a2, b2 = np.diag(a), np.array([[g[0], g[0]], [-g[1], g[1]]])
        a2.setflags(write=False)
        b2.setflags(write=False)
        self._a, self._b = a2, b2
        self.a_diag = np.array([a[0], a[1], 0.0, 0.0])
        self.b_inv_t = np.zeros((4, 4))
        self.b_inv_t[0:2, 2:4] = np.linalg.inv(b2).T


def lqr_config_for_plant(plant: PlantOptions, dt: float, config: ControllerConfig | None = None) -> ControllerConfig:
    """``config`` (default :class:`ControllerConfig`) with the design its plant calls for: on a plant driven by
    the wheel torques alone (``physical``, ``mujoco``, a registered plant like them), the two-motor model with the
    plant's wheel inertia, sampled at ``dt``; on a plant that takes the body forces (eq. 22's), eq. 22."""
    from wmr_gym.plants.registry import plant_spec

    config = config or ControllerConfig()
    spec = plant_spec(plant.model)
    if {"F_L", "F_R"} & set(spec.inputs):
        return replace(config, lqr_model="eq22")
    params = (
        plant.model_params if plant.model_params is not None else (spec.params_type() if spec.params_type else None)
    )
    inertia = float(getattr(params, "wheel_inertia", 0.0))
    return replace(config, lqr_model="no_slip", wheel_inertia=inertia, design_period=float(dt))


@lru_cache(maxsize=256)
def design_inverse(robot: RobotParams, config: ControllerConfig) -> InverseDynamics:
    """The inverse dynamics the LQR law designs with and feeds forward through: eq. 22's, or the no-slip robot's."""
    if config.lqr_model == "no_slip":
        return NoSlipInverse(robot, config.wheel_inertia)
    return InverseDynamics.of(robot)


def _fold(q: np.ndarray, robot: RobotParams) -> np.ndarray:
    """Weights (..., 4) on [V, omega, omega_L, omega_R] as weights (..., 2) on [V, omega]: the wheel speeds' q3, q4
    fold onto the body speeds through omega_L,R = (V -+ b omega) / r, their cross term 2 b (q4 - q3) V omega / r^2
    dropped (a diagonal Q). Linear, so it maps directions of the weights too."""
    radius, half = robot.wheel_radius, 0.5 * robot.track_width
    wheels = q[..., 2] + q[..., 3]
    return np.stack([q[..., 0] + wheels / radius**2, q[..., 1] + wheels * half * half / radius**2], axis=-1)


def _design_weights(q: np.ndarray, r: np.ndarray, robot: RobotParams, config: ControllerConfig):
    """The LQR's (Q, R) diagonals on the design model's states and inputs: eq. 22's, the given ones; the no-slip
    robot's (states V, omega; inputs the two torques), :func:`_fold` of Q and the torques' r3, r4."""
    if config.lqr_model != "no_slip":
        return q, r
    return _fold(q, robot), r[..., 2:4]


def _embed(k: np.ndarray) -> np.ndarray:
    """A no-slip gain (..., 2, 2) on [V, omega] -> [tau_L, tau_R] in eq. 22's (..., 4, 4) layout."""
    out = np.zeros(k.shape[:-2] + (4, 4))
    out[..., 2:4, 0:2] = k
    return out


class LQRDynamics(DynamicLaw):
    """Track x_ref = [V_c, omega_c, omega_L,c, omega_R,c] with LQR plus feed-forward.

    ``u = u_ff - K (x - x_ref)``, ``u_ff = B^-1 (xdot_ref - A x_ref)``, K from the
    Riccati equation (eqs. 28-29) for each run's Q and R. xdot_ref is the
    first-order ("dirty") derivative of the sampled x_ref with time constant
    ``config.derivative_filter``, discretised exactly: the filter state w moves by
    ``alpha (x_ref - w)`` per period (alpha = 1 - exp(-dt / tau)) and xdot_ref is that
    move divided by dt, so under the nominal model the plant, integrated exactly
    over the period, moves with w. The filter state starts at the measured x, so
    the feed-forward carries the start-up. With ``config.feedforward = False`` only the
    static friction term ``-B^-1 A x_ref`` remains.

    Parameters
    ----------
    q_diag, r_diag : ndarray (n, 4)
        Diagonals of Q and R per run.
    robot : RobotParams
        The controller's (nominal) model.
    config : ControllerConfig
    """

    def __init__(self, q_diag: np.ndarray, r_diag: np.ndarray, robot: RobotParams, config: ControllerConfig) -> None:
        self.robot = robot
        self.config = config
        self.inverse = design_inverse(robot, config)
        self.a, self.b = self.inverse.matrices  # the design model's (4 x 4 on eq. 22, 2 x 2 on the no-slip robot)
        self.q_diag = np.atleast_2d(np.asarray(q_diag, dtype=float))
        self.r_diag = np.atleast_2d(np.asarray(r_diag, dtype=float))
        self._q_design, self._r_design = _design_weights(self.q_diag, self.r_diag, robot, config)
        self.discrete = self.no_slip_model(config) and config.design_period > 0
        if self.discrete:
            self._ad, self._bd = _sampled(self.a, self.b, config.design_period)
            self._k_design = dlqr_gains(self._ad, self._bd, self._q_design, self._r_design)
        else:
            self._k_design = lqr_gains(self.a, self.b, self._q_design, self._r_design)
        self.no_slip = config.lqr_model == "no_slip"
        self.k = _embed(self._k_design) if self.no_slip else self._k_design  # (n, 4, 4)
        self._filter_state: np.ndarray | None = None

    @staticmethod
    def no_slip_model(config: ControllerConfig) -> bool:
        return config.lqr_model == "no_slip"

    def reset(self, *, dt: float, horizon: float, x: np.ndarray) -> None:
        self._filter_state = np.array(x, dtype=float, copy=True)
        self._alpha = -np.expm1(-dt / self.config.derivative_filter)
        self._inv_dt = 1.0 / dt

    def kernel(self, *, dt: float, horizon: float, x: np.ndarray) -> LawKernel:
        """Rows [r, D, alpha, 1/dt, feedforward, K (16, row-major), inverse dynamics (20)].

        State: the filter w (4), then scratch for x_ref and xdot_ref (no allocation per step).
        """
        n = self.k.shape[0]
        head, inverse = _constant_rows(self.robot, self.config, float(dt))
        params = np.empty((n, head.size + 16 + inverse.size))  # the rows: [head, K, inverse], K the only per-run part
        params[:, : head.size] = head
        params[:, head.size : head.size + 16] = self.k.reshape(n, 16)
        params[:, head.size + 16 :] = inverse
        state = np.zeros((n, 12))
        state[:, :4] = x
        return LawKernel(lqr_dynamics_step, params, state)

    #: The columns of :meth:`kernel`'s rows that hold K (row-major).
    K_COLUMNS = slice(5, 21)

    def gain_tangents(self, dq: np.ndarray, dr: np.ndarray) -> np.ndarray:
        """dK (n, D, 16), row-major like :attr:`K_COLUMNS`, for D directions dQ = diag(dq), dR = diag(dr) (n, D, 4)."""
        if self.no_slip:
            dq, dr = _fold(dq, self.robot), dr[..., 2:4]
        if self.discrete:
            dk = dlqr_gain_tangents(self._ad, self._bd, self._q_design, self._r_design, self._k_design, dq, dr)
        else:
            dk = lqr_gain_tangents(self.a, self.b, self._r_design, self._k_design, dq, dr)
        if self.no_slip:
            dk = _embed(dk)
        return dk.reshape(dk.shape[0], dk.shape[1], 16)

    def reference_state(self, command: np.ndarray) -> np.ndarray:
        """x_ref (n, 4) for commanded body speeds (n, 2)."""
        wheels = wheel_speeds(command[:, 0], command[:, 1], self.robot)
        return np.concatenate([command, wheels], axis=1)

    def __call__(self, command: np.ndarray, x: np.ndarray) -> np.ndarray:
        x_ref = self.reference_state(command)
        w = self._filter_state
        step = self._alpha * (x_ref - w)
        xdot_ref = step * self._inv_dt if self.config.feedforward else np.zeros_like(x_ref)
        w += step
        u_ff = self.inverse(xdot_ref, x_ref)
        return u_ff - (self.k * (x - x_ref)[:, None, :]).sum(axis=2)  # fixed order, as the compiled loop


def _sampled(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold sampling of xdot = diag(a) x + B u over h: (e^{a h}, diag(phi) B)."""
    from wmr_gym.plants.base import integral_factors

    decay, phi, _ = integral_factors(np.diag(a), h)
    return np.diag(decay), phi[:, None] * b


def dlqr_gains(ad: np.ndarray, bd: np.ndarray, q_diag: np.ndarray, r_diag: np.ndarray) -> np.ndarray:
    """Discrete-time LQR gains K = (R + B^T P B)^-1 B^T P A, P from the DARE, one per (Q, R) row: (n, m, k).

    scipy's DARE solver on every path (numba or not), so the gains are the same bits everywhere; a row whose
    weights repeat another's is solved once (a robust batch repeats each candidate's weights)."""
    from scipy.linalg import solve_discrete_are

    q_diag, r_diag = np.atleast_2d(q_diag), np.atleast_2d(r_diag)
    out = np.empty((q_diag.shape[0], bd.shape[1], ad.shape[0]))
    solved: dict[bytes, np.ndarray] = {}
    for i in range(q_diag.shape[0]):
        key = q_diag[i].tobytes() + r_diag[i].tobytes()
        if key not in solved:
            q, r = np.diag(q_diag[i]), np.diag(r_diag[i])
            with np.errstate(all="ignore"):
                try:
                    p = solve_discrete_are(ad, bd, q, r)
                    solved[key] = np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)
                except (np.linalg.LinAlgError, ValueError):
                    solved[key] = np.full((bd.shape[1], ad.shape[0]), np.nan)
        out[i] = solved[key]
    return out


def dlqr_gain_tangents(ad, bd, q_diag, r_diag, k, dq, dr) -> np.ndarray:
    """Exact directional derivatives dK (n, D, m, k) of :func:`dlqr_gains` along dQ = diag(dq), dR = diag(dr).

    At the optimum P = Acl^T P Acl + Q + K^T R K (Acl = A - B K), whose derivative is the discrete Lyapunov
    equation dP = Acl^T dP Acl + dQ + K^T dR K (the dK terms cancel at the optimum); K = S^-1 B^T P A with
    S = R + B^T P B gives dK = S^-1 (B^T dP Acl - dR K)."""
    from scipy.linalg import solve_discrete_are, solve_discrete_lyapunov

    n, dirs = dq.shape[0], dq.shape[1]
    out = np.empty((n, dirs) + k.shape[1:])
    for i in range(n):
        kk, r = k[i], np.diag(r_diag[i])
        acl = ad - bd @ kk
        p = solve_discrete_are(ad, bd, np.diag(q_diag[i]), r)
        s_inv = np.linalg.inv(r + bd.T @ p @ bd)
        for d in range(dirs):
            rhs = np.diag(dq[i, d]) + kk.T @ np.diag(dr[i, d]) @ kk
            dp = solve_discrete_lyapunov(acl.T, rhs)
            out[i, d] = s_inv @ (bd.T @ dp @ acl - np.diag(dr[i, d]) @ kk)
    return out


@lru_cache(maxsize=64)
def _constant_rows(robot: RobotParams, config: ControllerConfig, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The parts of :meth:`LQRDynamics.kernel`'s rows no run's weights move: [r, D, alpha, 1/dt, feedforward] and
    the packed inverse dynamics (cached: an env step builds one controller a step)."""
    alpha = -np.expm1(-dt / config.derivative_filter)
    head = np.array([robot.wheel_radius, robot.track_width, alpha, 1.0 / dt, config.feedforward], dtype=float)
    inverse = np.array(design_inverse(robot, config).packed(), dtype=float)
    head.setflags(write=False)
    inverse.setflags(write=False)
    return head, inverse


@kernel
def lqr_dynamics_step(p, s, command, x, out):
    """Compiled :meth:`LQRDynamics.__call__` for one run (rows of :meth:`LQRDynamics.kernel`)."""
    w, x_ref, xdot_ref = s[0:4], s[4:8], s[8:12]
    x_ref[0], x_ref[1] = command[0], command[1]
    x_ref[2], x_ref[3] = wheel_speed_pair(command[0], command[1], fixed(p[0]), fixed(p[1]))
    for i in range(4):
        step = fixed(p[2]) * (x_ref[i] - w[i])
        xdot_ref[i] = step * fixed(p[3]) if p[4] != 0.0 else 0.0
        w[i] += step
    inverse_dynamics_step(p, 21, xdot_ref, x_ref, out)
    for i in range(4):
        fb = 0.0
        for j in range(4):
            fb += p[5 + 4 * i + j] * (x[j] - x_ref[j])
        out[i] -= fb
