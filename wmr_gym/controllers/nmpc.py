"""A nonlinear MPC on the simulator's own plant (CasADi; the ``mpc`` extra): the yardstick for the tuned controllers.

At every control sample it solves, for each run, the optimal control problem

    min  sum_{k=1..N-1} |p_k - p_ref,k|^2_Q + w_N |p_N - p_ref,N|^2_Q + sum_{k=1..N} |v_k - v_ref,k|^2_Qv
         + sum_{k=0..N-1} |u_k|^2_R

(the last node's pose error weighted w_N in place of 1, ``w_terminal``)
    s.t. s_{k+1} = F(s_k, u_k) (k < N),  s_0 = the measured state,  |u_k| <= the run's limits

by multiple shooting: the states s_k = (X, Y, theta, V, omega, omega_L, omega_R) and inputs
u_k = (F_L, F_R, tau_L, tau_R) are all decision variables, linked by the simulator's exact
discretisation F (:class:`wmr_gym.plants.paper.Eq22Step`: the zero-order hold of eq. 22, and the
pose along the arc of the mean speed). The reference over the horizon is the task's own
samples (the loop hands them over before the first step: :meth:`NMPCController.preview`).
The first input is applied; the next solve starts from the previous solution shifted by
one sample. A failed solve applies the previous plan's next input; it is counted.

The weights are the tunable parameters (:data:`NMPC_PARAMS`, on log scales); the horizon,
the solver and the input limits are :class:`NMPCSettings` (frozen), stated per spec.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from wmr_gym.config import ControllerConfig, RobotParams
from wmr_gym.controllers.base import Controller
from wmr_gym.model import dynamics_matrices

__all__ = ["NMPCSettings", "NMPCController", "NMPC_PARAMS", "NMPC_BOUNDS", "NMPC_DEFAULT", "SOLVERS", "require_casadi"]

#: The tunable weights: position, heading, body speeds (V, omega), forces, torques, terminal factor.
NMPC_PARAMS = ("q_pos", "q_theta", "q_speed", "r_force", "r_torque", "w_terminal")
NMPC_BOUNDS = ((1.0, 1e6), (1e-2, 1e5), (1e-4, 1e3), (1e-9, 1e-1), (1e-9, 1e-1), (1.0, 1e3))
NMPC_DEFAULT = (1e5, 1e3, 1.0, 1e-6, 1e-6, 10.0)
#: The NLP solvers offered: CasADi's IPOPT (interior point) and its SQP method with the qrqp QP solver. (SQP with
#: OSQP was tried and refused: the exact Lagrangian Hessian is indefinite, which OSQP cannot take; 1,206 of 1,207
#: solves failed on the S-shape.)
SOLVERS = ("ipopt", "sqp_qrqp")


def require_casadi():
    """CasADi, or an ImportError naming the extra that installs it."""
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - the mpc extra is installed in CI
        raise ImportError("controller 'nmpc' needs CasADi: pip install -e '.[mpc]' (the mpc extra)") from exc
    return casadi


@dataclass(frozen=True)
class NMPCSettings:
    """What is fixed for an NMPC: the horizon (samples), the solver, its iteration cap and the input limits.

    ``force_limit`` and ``torque_limit`` (N, N m; None: only the simulator's divergence bound) are hard
    constraints of every solve. ``max_iter`` bounds one solve (a solve that reaches it is a failure).
    """

    horizon: int = 10
    solver: str = "sqp_qrqp"
    max_iter: int = 50
    force_limit: float | None = None
    torque_limit: float | None = None
    bound: float = 0.99e4  # |u| <= bound always (below SimConfig.max_control, past which a run has diverged)

    def __post_init__(self) -> None:
        if not isinstance(self.horizon, int) or isinstance(self.horizon, bool) or self.horizon < 1:
            raise ValueError(f"NMPC horizon must be an integer >= 1 (samples), got {self.horizon!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown NMPC solver {self.solver!r}; valid: {list(SOLVERS)}")
        if not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ValueError(f"NMPC max_iter must be an integer >= 1, got {self.max_iter!r}")
        for name in ("force_limit", "torque_limit"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ValueError(f"NMPC {name} must be None or finite and > 0, got {v!r}")

    def input_bounds(self) -> np.ndarray:
        """|u_j| <= this (4,)."""
        force = self.bound if self.force_limit is None else min(self.force_limit, self.bound)
        torque = self.bound if self.torque_limit is None else min(self.torque_limit, self.bound)
        return np.array([force, force, torque, torque])


@dataclass
class SolveStats:
    """Per run: each solve's seconds and iterations, and the failures (the previous plan's input applied)."""

    seconds: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    failures: int = 0

    def summary(self) -> dict[str, float]:
        s = np.asarray(self.seconds) * 1e3
        if s.size == 0:
            return {"solves": 0, "failures": self.failures}
        return {"solves": int(s.size), "failures": self.failures, "ms_mean": float(s.mean()),
                "ms_p95": float(np.percentile(s, 95)), "ms_max": float(s.max()),
                "iterations_mean": float(np.mean(self.iterations))}  # fmt: skip


def plant_step_function(robot: RobotParams, dt: float):
    """F(s (7), u (4)) -> s' as a CasADi function: the simulator's exact step of eq. 22 (Eq22Step) in symbols."""
    ca = require_casadi()
    a, b = dynamics_matrices(robot)
    a_diag = np.diag(a)
    decay = np.exp(a_diag * dt)
    phi = np.where(a_diag == 0.0, dt, np.expm1(a_diag * dt) / np.where(a_diag == 0.0, 1.0, a_diag))
    s, u = ca.SX.sym("s", 7), ca.SX.sym("u", 4)
    bu = ca.mtimes(ca.DM(b), u)
    x = s[3:7]
    dtheta = dt * x[1] + 0.5 * dt * dt * bu[1]
    dist = dt * x[0] + 0.5 * dt * dt * bu[0]
    half = 0.5 * dtheta
    small = ca.fabs(half) < 1e-6
    safe = ca.if_else(small, 1.0, half)  # no 0/0 in the branch not taken (nor in its derivatives)
    sinc = ca.if_else(small, 1.0 - half * half / 6.0, ca.sin(safe) / safe)
    chord = dist * sinc
    mid = s[2] + half
    new = ca.vertcat(s[0] + chord * ca.cos(mid), s[1] + chord * ca.sin(mid), s[2] + dtheta,
                     x * ca.DM(decay) + bu * ca.DM(phi))  # fmt: skip
    return ca.Function("F", [s, u], [new])


class NMPCProblem:
    """The multiple-shooting NLP of one horizon, compiled once and solved for any run's state, reference, weights."""

    def __init__(self, robot: RobotParams, dt: float, settings: NMPCSettings) -> None:
        ca = require_casadi()
        n = settings.horizon
        self.settings, self.n = settings, n
        step = plant_step_function(robot, dt)
        s = ca.SX.sym("s", 7, n + 1)
        u = ca.SX.sym("u", 4, n)
        s0, ref, w = ca.SX.sym("s0", 7), ca.SX.sym("ref", 5, n + 1), ca.SX.sym("w", len(NMPC_PARAMS))
        cost, cons = 0, [s[:, 0] - s0]
        for k in range(n):
            cons.append(s[:, k + 1] - step(s[:, k], u[:, k]))
            cost += w[3] * (u[0, k] ** 2 + u[1, k] ** 2) + w[4] * (u[2, k] ** 2 + u[3, k] ** 2)
            scale = w[5] if k + 1 == n else 1.0
            e = s[0:3, k + 1] - ref[0:3, k + 1]
            cost += scale * (w[0] * (e[0] ** 2 + e[1] ** 2) + w[1] * e[2] ** 2)
            cost += w[2] * ((s[3, k + 1] - ref[3, k + 1]) ** 2 + (s[4, k + 1] - ref[4, k + 1]) ** 2)
        z = ca.vertcat(ca.reshape(s, -1, 1), ca.reshape(u, -1, 1))
        nlp = {"x": z, "f": cost, "g": ca.vertcat(*cons), "p": ca.vertcat(s0, ca.reshape(ref, -1, 1), w)}
        self.solver = self._make(ca, nlp)
        bound = settings.input_bounds()
        self.lbx = np.concatenate([np.full(7 * (n + 1), -np.inf), -np.tile(bound, n)])
        self.ubx = np.concatenate([np.full(7 * (n + 1), np.inf), np.tile(bound, n)])
        self.n_g = 7 * (n + 1)

    def _make(self, ca, nlp):
        st = self.settings
        if st.solver == "ipopt":
            opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": st.max_iter,
                    "ipopt.warm_start_init_point": "yes", "ipopt.sb": "yes"}  # fmt: skip
            return ca.nlpsol("nmpc", "ipopt", nlp, opts)
        qp_opts = {"print_iter": False, "print_header": False, "error_on_fail": False}
        opts = {"qpsol": "qrqp", "qpsol_options": qp_opts, "print_time": False, "print_header": False,
                "print_iteration": False, "print_status": False, "max_iter": st.max_iter,
                "error_on_fail": False}  # fmt: skip
        return ca.nlpsol("nmpc", "sqpmethod", nlp, opts)

    def solve(self, s0: np.ndarray, ref: np.ndarray, weights: np.ndarray, z0: np.ndarray):
        """(first input (4,), the whole solution z, ok, iterations)."""
        p = np.concatenate([s0, ref.reshape(-1), weights])  # ref (n+1, 5) row-major = CasADi's (5, n+1) by columns
        sol = self.solver(x0=z0, p=p, lbx=self.lbx, ubx=self.ubx, lbg=0.0, ubg=0.0)
        stats = self.solver.stats()
        ok = bool(stats.get("success", False))
        z = np.asarray(sol["x"]).reshape(-1)
        return z[self.n_g : self.n_g + 4], z, ok, int(stats.get("iter_count", 0))

    def shift(self, z: np.ndarray) -> np.ndarray:
        """The previous solution moved one sample on (the last state and input repeated): the warm start."""
        n = self.n
        s = z[: self.n_g].reshape(n + 1, 7)
        u = z[self.n_g :].reshape(n, 4)
        return np.concatenate([np.vstack([s[1:], s[-1:]]).reshape(-1), np.vstack([u[1:], u[-1:]]).reshape(-1)])

    def plan_input(self, z: np.ndarray, k: int) -> np.ndarray:
        """Input k of a solution's plan (the last one past its end)."""
        u = z[self.n_g :].reshape(self.n, 4)
        return u[min(k, self.n - 1)]


class NMPCController(Controller):
    """A batch of NMPCs, one per run, each with its weights (n, 6) (:data:`NMPC_PARAMS`); numpy backend only.

    ``stats`` holds each run's :class:`SolveStats` after an episode (solve times, iterations, failures).
    """

    param_names = NMPC_PARAMS

    def __init__(self, params: np.ndarray, robot: RobotParams | None = None, config: ControllerConfig | None = None,
                 settings: NMPCSettings | None = None) -> None:  # fmt: skip
        require_casadi()
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != len(NMPC_PARAMS) or not np.all(np.isfinite(p)) or np.any(p < 0):
            raise ValueError(f"NMPC weights must be (n, {len(NMPC_PARAMS)}), finite and >= 0, got {p.shape}")
        self.weights, self.robot = p, robot or RobotParams()
        self.settings = settings or NMPCSettings()
        self.n_runs = p.shape[0]
        self.stats: list[SolveStats] = []
        self._problem: NMPCProblem | None = None
        self._refs: np.ndarray | None = None

    def reset(self, *, dt: float, horizon: float, pose: np.ndarray, x: np.ndarray) -> None:
        if self._problem is None or self._dt != dt:
            self._problem, self._dt = NMPCProblem(self.robot, dt, self.settings), dt
        self._k = 0
        self._plans = [None] * self.n_runs
        self._since = [0] * self.n_runs
        self.stats = [SolveStats() for _ in range(self.n_runs)]
        self.command = None

    def preview(self, refs: np.ndarray) -> None:
        """The reference samples of the whole episode, (T, 5) or (T, n, 5) (the loop calls it after reset)."""
        r = np.asarray(refs, dtype=float)
        self._refs = np.repeat(r[:, None, :], self.n_runs, axis=1) if r.ndim == 2 else r

    def _window(self, i: int) -> np.ndarray:
        """The reference of run i over the horizon (n+1, 5), the last sample held past the end; theta unwrapped."""
        idx = np.minimum(np.arange(self._k, self._k + self._problem.n + 1), self._refs.shape[0] - 1)
        return self._refs[idx, i, :]

    def step(self, ref: np.ndarray, pose: np.ndarray, x: np.ndarray) -> np.ndarray:
        if self._refs is None:
            raise RuntimeError("NMPC needs the reference ahead: the loop calls preview(refs) after reset")
        out = np.empty((self.n_runs, 4))
        for i in range(self.n_runs):
            out[i] = self._step_run(i, pose[i], x[i])
        self._k += 1
        return out

    def _step_run(self, i: int, pose: np.ndarray, x: np.ndarray) -> np.ndarray:
        prob = self._problem
        window = self._window(i).copy()
        window[:, 2] = np.unwrap(window[:, 2])
        turns = np.round((pose[2] - window[0, 2]) / (2 * np.pi))  # the reference's heading near the robot's
        window[:, 2] += 2 * np.pi * turns
        s0 = np.concatenate([pose, x])
        plan = self._plans[i]
        z0 = prob.shift(plan) if plan is not None else np.concatenate([np.tile(s0, prob.n + 1), np.zeros(4 * prob.n)])
        t0 = time.perf_counter()
        try:
            u, z, ok, iters = prob.solve(s0, window, self.weights[i], z0)
            ok = ok and bool(np.all(np.isfinite(u)))
        except RuntimeError:
            ok, iters, z, u = False, 0, None, None
        st = self.stats[i]
        st.seconds.append(time.perf_counter() - t0)
        st.iterations.append(iters)
        if ok:
            self._plans[i], self._since[i] = z, 0
            return u
        st.failures += 1
        if plan is None:
            return np.zeros(4)
        self._since[i] += 1
        return prob.plan_input(plan, self._since[i])
