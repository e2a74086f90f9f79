"""A nonlinear MPC on the simulator's own plant (CasADi; the ``mpc`` extra): the yardstick for the tuned controllers.

At every control sample it solves, for each run, the optimal control problem

    min  sum_{k=1..N-1} |p_k - p_ref,k|^2_Q + w_N |p_N - p_ref,N|^2_Q + sum_{k=1..N} |v_k - v_ref,k|^2_Qv
         + sum_{k=0..N-1} |u_k|^2_R

(the last node's pose error weighted w_N in place of 1, ``w_terminal``)
    s.t. s_{k+1} = F(s_k, u_k) (k < N),  s_0 = the measured state,  |u_k| <= the run's limits

by multiple shooting: the states s_k and inputs u_k are all decision variables, linked by the
exact discretisation F of one of two prediction models (:data:`MODELS`, ``NMPCSettings.model``):

* ``"paper"``: eq. 22, the states (X, Y, theta, V, omega, omega_L, omega_R) and the four inputs
  (F_L, F_R, tau_L, tau_R) (:class:`wmr_gym.plants.paper.Eq22Step`: the zero-order hold of eq. 22,
  the pose along the arc of the mean speed);
* ``"no_slip"``: the physical plant's no-slip body rows, the states (X, Y, theta, V, omega) and
  the two wheel torques (tau_L, tau_R) (:class:`wmr_gym.plants.physical.NoSlipStep`); the body
  forces it commands are 0 and ``r_force`` has no term.

Built through the registry (``controller="nmpc"``), the NMPC predicts with the model of the
problem's plant and takes its motor limits as hard bounds (:func:`settings_for_plant`): eq. 22
for a plant driven by the body forces too, the no-slip model for one whose motors carry only
the wheel torques (``"physical"``, ``"mujoco"``; ``docs/design.md#plants``). Its parameters are the
nominal robot's, not a scenario's. The reference over the horizon is the task's own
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

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams
from wmr_gym.controllers.base import Controller
from wmr_gym.model import dynamics_matrices
from wmr_gym.plants.base import integral_factors
from wmr_gym.plants.physical import PhysicalParams, body_matrices

__all__ = [
    "NMPCSettings",
    "NMPCController",
    "NMPC_PARAMS",
    "NMPC_BOUNDS",
    "NMPC_DEFAULT",
    "SOLVERS",
    "MODELS",
    "require_casadi",
    "plant_step_function",
    "no_slip_step_function",
    "settings_for_plant",
]

#: The tunable weights: position, heading, body speeds (V, omega), forces, torques, terminal factor.
NMPC_PARAMS = ("q_pos", "q_theta", "q_speed", "r_force", "r_torque", "w_terminal")
NMPC_BOUNDS = ((1.0, 1e6), (1e-2, 1e5), (1e-4, 1e3), (1e-9, 1e-1), (1e-9, 1e-1), (1.0, 1e3))
NMPC_DEFAULT = (1e5, 1e3, 1.0, 1e-6, 1e-6, 10.0)
#: The NLP solvers offered: CasADi's IPOPT (interior point) and its SQP method with the qrqp QP solver. (SQP with
#: OSQP was tried and refused: the exact Lagrangian Hessian is indefinite, which OSQP cannot take; 1,206 of 1,207
#: solves failed on the S-shape.)
SOLVERS = ("ipopt", "sqp_qrqp")
#: The prediction models: eq. 22 (four inputs), the physical plant's no-slip rows (two wheel torques).
MODELS = ("paper", "no_slip")


def require_casadi():
    """CasADi, or an ImportError naming the extra that installs it."""
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - the mpc extra is installed in CI
        raise ImportError("controller 'nmpc' needs CasADi: pip install -e '.[mpc]' (the mpc extra)") from exc
    return casadi


@dataclass(frozen=True)
class NMPCSettings:
    """What is fixed for an NMPC: the horizon (samples), the solver, its iteration cap, the input limits and
    the prediction model.

    ``force_limit`` and ``torque_limit`` (N, N m; None: only the simulator's divergence bound) are hard
    constraints of every solve. ``max_iter`` bounds one solve (a solve that reaches it is a failure).
    ``model`` is one of :data:`MODELS`; ``model_params`` the no-slip model's wheel inertia
    (:class:`~wmr_gym.plants.physical.PhysicalParams`; None: its default).
    """

    horizon: int = 10
    solver: str = "sqp_qrqp"
    max_iter: int = 50
    force_limit: float | None = None
    torque_limit: float | None = None
    bound: float = 0.99e4  # |u| <= bound always (below SimConfig.max_control, past which a run has diverged)
    model: str = "paper"
    model_params: PhysicalParams | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.horizon, int) or isinstance(self.horizon, bool) or self.horizon < 1:
            raise ValueError(f"NMPC horizon must be an integer >= 1 (samples), got {self.horizon!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown NMPC solver {self.solver!r}; valid: {list(SOLVERS)}")
        if not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ValueError(f"NMPC max_iter must be an integer >= 1, got {self.max_iter!r}")
        if self.model not in MODELS:
            raise ValueError(f"unknown NMPC prediction model {self.model!r}; valid: {list(MODELS)}")
        if self.model_params is not None and not isinstance(self.model_params, PhysicalParams):
            raise ValueError(f"NMPC model_params must be None or PhysicalParams, got {self.model_params!r}")
        for name in ("force_limit", "torque_limit"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ValueError(f"NMPC {name} must be None or finite and > 0, got {v!r}")

    def input_bounds(self) -> np.ndarray:
        """|u_j| <= this (4,), in the order of the commands (F_L, F_R, tau_L, tau_R)."""
        force = self.bound if self.force_limit is None else min(self.force_limit, self.bound)
        torque = self.bound if self.torque_limit is None else min(self.torque_limit, self.bound)
        return np.array([force, force, torque, torque])


def settings_for_plant(plant: PlantOptions | None, **overrides) -> NMPCSettings:
    """The NMPC's settings for a plant: its prediction model and its motors' limits as hard bounds.

    A plant whose inputs include the body forces (eq. 22's, ``"paper"``) gets the ``"paper"`` model; one
    driven by the wheel torques alone (``"physical"``, ``"mujoco"``, a registered plant with those inputs)
    gets ``"no_slip"``, with the plant's wheel inertia when its parameters name one. ``overrides`` are
    further :class:`NMPCSettings` fields.
    """
    from wmr_gym.plants.registry import plant_spec

    plant = plant or PlantOptions()
    torques_only = not ({"F_L", "F_R"} & set(plant_spec(plant.model).inputs))
    fields: dict = {"torque_limit": plant.torque_limit, "force_limit": plant.force_limit}
    if torques_only:
        inertia = getattr(plant.model_params, "wheel_inertia", None)
        fields["model"] = "no_slip"
        fields["model_params"] = None if inertia is None else PhysicalParams(wheel_inertia=inertia)
    return NMPCSettings(**{**fields, **overrides})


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


def _arc_pose(ca, pose, dist, dtheta):
    """The pose after ``dist`` along an arc turning ``dtheta`` (:func:`wmr_gym.plants.base.arc_pose` in symbols)."""
    half = 0.5 * dtheta
    small = ca.fabs(half) < 1e-6
    safe = ca.if_else(small, 1.0, half)  # no 0/0 in the branch not taken (nor in its derivatives)
    sinc = ca.if_else(small, 1.0 - half * half / 6.0, ca.sin(safe) / safe)
    chord = dist * sinc
    mid = pose[2] + half
    return ca.vertcat(pose[0] + chord * ca.cos(mid), pose[1] + chord * ca.sin(mid), pose[2] + dtheta)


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
    new = ca.vertcat(_arc_pose(ca, s, dist, dtheta), x * ca.DM(decay) + bu * ca.DM(phi))
    return ca.Function("F", [s, u], [new])


def no_slip_step_function(robot: RobotParams, params: PhysicalParams | None, dt: float):
    """F(s (5), u (2)) -> s' as a CasADi function: the physical plant's exact step (NoSlipStep) in symbols.

    s = (X, Y, theta, V, omega), u = (tau_L, tau_R); the wheel speeds follow the body."""
    ca = require_casadi()
    a, g = body_matrices(robot, params or PhysicalParams())
    decay, phi, psi = integral_factors(a, dt)
    s, u = ca.SX.sym("s", 5), ca.SX.sym("u", 2)
    c_v, c_w = g[0] * (u[0] + u[1]), g[1] * (u[1] - u[0])
    dist = s[3] * phi[0] + c_v * psi[0]
    dtheta = s[4] * phi[1] + c_w * psi[1]
    new = ca.vertcat(_arc_pose(ca, s, dist, dtheta), s[3] * decay[0] + c_v * phi[0], s[4] * decay[1] + c_w * phi[1])
    return ca.Function("F", [s, u], [new])


@dataclass(frozen=True)
class PredictionModel:
    """One prediction model of the NLP: its step, its state and input sizes, the commands its inputs are
    (indices into (F_L, F_R, tau_L, tau_R)), and which weight prices each input (3: r_force, 4: r_torque)."""

    step: object
    n_s: int
    commands: tuple[int, ...]
    prices: tuple[int, ...]

    @property
    def n_u(self) -> int:
        return len(self.commands)

    def state(self, pose: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The model's state of the measured pose (3,) and dynamic state (4,)."""
        return np.concatenate([pose, x[: self.n_s - 3]])

    def command(self, u: np.ndarray) -> np.ndarray:
        """The four commands of the model's inputs (the others 0)."""
        out = np.zeros(4)
        out[list(self.commands)] = u
        return out


def prediction_model(robot: RobotParams, dt: float, settings: NMPCSettings) -> PredictionModel:
    """The model ``settings.model`` of ``robot`` at the period ``dt``."""
    if settings.model == "paper":
        return PredictionModel(plant_step_function(robot, dt), 7, (0, 1, 2, 3), (3, 3, 4, 4))
    return PredictionModel(no_slip_step_function(robot, settings.model_params, dt), 5, (2, 3), (4, 4))


class NMPCProblem:
    """The multiple-shooting NLP of one horizon, compiled once and solved for any run's state, reference, weights."""

    def __init__(self, robot: RobotParams, dt: float, settings: NMPCSettings) -> None:
        ca = require_casadi()
        n = settings.horizon
        self.settings, self.n = settings, n
        self.model = model = prediction_model(robot, dt, settings)
        ns, nu = model.n_s, model.n_u
        s = ca.SX.sym("s", ns, n + 1)
        u = ca.SX.sym("u", nu, n)
        s0, ref, w = ca.SX.sym("s0", ns), ca.SX.sym("ref", 5, n + 1), ca.SX.sym("w", len(NMPC_PARAMS))
        cost, cons = 0, [s[:, 0] - s0]
        for k in range(n):
            cons.append(s[:, k + 1] - model.step(s[:, k], u[:, k]))
            cost += sum(w[model.prices[j]] * u[j, k] ** 2 for j in range(nu))
            scale = w[5] if k + 1 == n else 1.0
            e = s[0:3, k + 1] - ref[0:3, k + 1]
            cost += scale * (w[0] * (e[0] ** 2 + e[1] ** 2) + w[1] * e[2] ** 2)
            cost += w[2] * ((s[3, k + 1] - ref[3, k + 1]) ** 2 + (s[4, k + 1] - ref[4, k + 1]) ** 2)
        z = ca.vertcat(ca.reshape(s, -1, 1), ca.reshape(u, -1, 1))
        nlp = {"x": z, "f": cost, "g": ca.vertcat(*cons), "p": ca.vertcat(s0, ca.reshape(ref, -1, 1), w)}
        self.solver = self._make(ca, nlp)
        bound = settings.input_bounds()[list(model.commands)]
        self.lbx = np.concatenate([np.full(ns * (n + 1), -np.inf), -np.tile(bound, n)])
        self.ubx = np.concatenate([np.full(ns * (n + 1), np.inf), np.tile(bound, n)])
        self.n_g = ns * (n + 1)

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
        """(first command (4,), the whole solution z, ok, iterations); ``s0`` is the model's state."""
        p = np.concatenate([s0, ref.reshape(-1), weights])  # ref (n+1, 5) row-major = CasADi's (5, n+1) by columns
        sol = self.solver(x0=z0, p=p, lbx=self.lbx, ubx=self.ubx, lbg=0.0, ubg=0.0)
        stats = self.solver.stats()
        ok = bool(stats.get("success", False))
        z = np.asarray(sol["x"]).reshape(-1)
        return self.plan_input(z, 0), z, ok, int(stats.get("iter_count", 0))

    def start(self, s0: np.ndarray) -> np.ndarray:
        """The first solve's starting point: the state held over the horizon, no input."""
        return np.concatenate([np.tile(s0, self.n + 1), np.zeros(self.model.n_u * self.n)])

    def shift(self, z: np.ndarray) -> np.ndarray:
        """The previous solution moved one sample on (the last state and input repeated): the warm start."""
        n, ns, nu = self.n, self.model.n_s, self.model.n_u
        s = z[: self.n_g].reshape(n + 1, ns)
        u = z[self.n_g :].reshape(n, nu)
        return np.concatenate([np.vstack([s[1:], s[-1:]]).reshape(-1), np.vstack([u[1:], u[-1:]]).reshape(-1)])

    def plan_input(self, z: np.ndarray, k: int) -> np.ndarray:
        """The commands (4,) of input k of a solution's plan (the last one past its end)."""
        u = z[self.n_g :].reshape(self.n, self.model.n_u)
        return self.model.command(u[min(k, self.n - 1)])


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
        s0 = prob.model.state(pose, x)
        plan = self._plans[i]
        z0 = prob.shift(plan) if plan is not None else prob.start(s0)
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
