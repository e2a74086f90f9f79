"""Frozen configuration objects of the simulator (docs/design.md#the-robot, #the-hybrid-controller, #cost-and-metrics).

Every number the simulation depends on is a field of one of these dataclasses;
they are passed in, never read from module globals. Each validates its fields on
construction and raises :class:`ValueError` naming the field and its valid range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["LQR_MODELS", "RobotParams", "PlantOptions", "ControllerConfig", "SimConfig", "check_config_kwargs"]


def _require(cond: bool, message: str) -> None:
    if not cond:
        raise ValueError(message)


def _positive(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        _require(
            isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
            f"{type(obj).__name__}.{name} must be a finite number > 0, got {value!r}",
        )


def _non_negative(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        _require(
            isinstance(value, (int, float)) and math.isfinite(value) and value >= 0,
            f"{type(obj).__name__}.{name} must be a finite number >= 0, got {value!r}",
        )


@dataclass(frozen=True)
class RobotParams:
    """Physical parameters of the differential-drive robot (paper Table 1).

    Attributes
    ----------
    wheel_radius : float
        r, metres (0.05).
    track_width : float
        D, distance between the wheels, metres (0.27).
    mass : float
        m, kg (4).
    inertia : float
        I, kg m^2 (2.5). The paper uses the one I both for the body's yaw inertia
        (eq. 8, 15) and for each wheel (eq. 16-19); so do we.
    friction : float
        F, viscous wheel friction, N m s/rad. Not given in the paper; 0.05 is our
        choice: it makes the wheel's open-loop time constant I/F = 50 s, i.e. a
        lightly damped wheel, which is what a small geared hub motor looks like
        next to I = 2.5 kg m^2. It enters A (eq. 22) and the feed-forward.
    """

    wheel_radius: float = 0.05
    track_width: float = 0.27
    mass: float = 4.0
    inertia: float = 2.5
    friction: float = 0.05

    def __post_init__(self) -> None:
        _positive(self, "wheel_radius", "track_width", "mass", "inertia")
        _non_negative(self, "friction")


#: The plant model a :class:`PlantOptions` names unless told otherwise: the paper's eq. 22.
DEFAULT_PLANT = "paper"

#: ``check(model, model_params) -> model_params``: the plant registry's check of a model's name and its
#: parameters (:func:`wmr_gym.plants.registry.coerce_model_params`), installed by the registry when it
#: is imported, so that this module, which the registry imports, does not import it back.
_PLANT_CHECK = None


def install_plant_check(check) -> None:
    """Install the plant registry's check of ``PlantOptions.model`` and ``model_params`` (the registry calls it)."""
    global _PLANT_CHECK
    _PLANT_CHECK = check


@dataclass(frozen=True)
class PlantOptions:
    """Ways the simulated plant may differ from the controller's model; all off by default.

    The controller always designs with the nominal :class:`RobotParams`; these
    options change only the simulated robot.

    Attributes
    ----------
    mass_factor, inertia_factor, friction_factor : float
        Multiply the plant's m, I and F (parameter mismatch). Must be > 0 (>= 0 for
        friction).
    torque_limit : float or None
        Saturation of each wheel torque tau_L, tau_R, N m. ``None``: no limit.
    force_limit : float or None
        Saturation of each wheel force F_L, F_R, N. ``None``: no limit.
    pose_noise_sd : float
        Standard deviation of white Gaussian noise added to the measured X, Y (m)
        and theta (rad) that the controller sees, per control sample.
    velocity_noise_sd : float
        Standard deviation of white noise on the measured dynamic state
        [V, omega, omega_L, omega_R] (SI units), per control sample.
    disturbance_torque : float
        Constant torque, N m, added to both wheel torques (a slope or a drag).
    model : str
        The plant model, a registered name (:func:`wmr_gym.available_plants`): ``"paper"``
        (eq. 22, the default), ``"physical"`` (no-slip differential drive), ``"mujoco"``.
        The factors above apply to any of them (to its m, I and f).
    model_params : dataclass or dict, optional
        The model's own parameters (e.g. :class:`wmr_gym.plants.PhysicalParams`); a dict
        is turned into the model's dataclass. None: the model's defaults.
    """

    mass_factor: float = 1.0
    inertia_factor: float = 1.0
    friction_factor: float = 1.0
    torque_limit: float | None = None
    force_limit: float | None = None
    pose_noise_sd: float = 0.0
    velocity_noise_sd: float = 0.0
    disturbance_torque: float = 0.0
    model: str = DEFAULT_PLANT
    model_params: object = None

    def __post_init__(self) -> None:
        if self.model != DEFAULT_PLANT or self.model_params is not None:
            if _PLANT_CHECK is None:  # pragma: no cover - importing wmr_gym installs it
                raise RuntimeError("import wmr_gym before naming a plant model")
            object.__setattr__(self, "model_params", _PLANT_CHECK(self.model, self.model_params))
        _positive(self, "mass_factor", "inertia_factor")
        _non_negative(self, "friction_factor", "pose_noise_sd", "velocity_noise_sd")
        for name in ("torque_limit", "force_limit"):
            if getattr(self, name) is not None:
                _positive(self, name)
        _require(
            math.isfinite(self.disturbance_torque),
            f"PlantOptions.disturbance_torque must be finite, got {self.disturbance_torque!r}",
        )

    @property
    def noisy(self) -> bool:
        """Whether the plant draws random numbers (sensor noise)."""
        return self.pose_noise_sd > 0 or self.velocity_noise_sd > 0

    def plant_params(self, robot: RobotParams) -> RobotParams:
        """The simulated robot: ``robot`` with the mismatch factors applied."""
        return RobotParams(
            wheel_radius=robot.wheel_radius,
            track_width=robot.track_width,
            mass=robot.mass * self.mass_factor,
            inertia=robot.inertia * self.inertia_factor,
            friction=robot.friction * self.friction_factor,
        )


#: The models an LQR law may design with (:attr:`ControllerConfig.lqr_model`).
LQR_MODELS = ("eq22", "no_slip")


@dataclass(frozen=True)
class ControllerConfig:
    """Fixed (untuned) settings of the hybrid controller (docs/design.md#the-hybrid-controller).

    Attributes
    ----------
    lookahead : float
        L, metres, of the line-of-sight term atan(e2 / L) added to the heading
        error. Our addition to the paper (without it a robot beside the path never
        returns); 0.1 m, i.e. a 1 cm cross-track error asks for ~0.1 rad of heading.
    feedforward : bool
        Use u_ff = B^-1 (xdot_ref - A x_ref) in the LQR tracking law; without it
        the loop loses the S-shape (docs/design.md#the-hybrid-controller).
    derivative_filter : float
        Time constant, s, of the first-order ("dirty") derivative that estimates
        xdot_ref from the sampled x_ref. 0.1 s removes the torque spikes of a raw
        finite difference at each arc end.
    lqr_model : str
        The model the LQR laws design with (:data:`LQR_MODELS`). ``"eq22"``: the paper's, four inputs (two
        body forces and two wheel torques) and one inertia for the body and the wheels. ``"no_slip"``: the
        robot a real base is, two wheel torques and the wheels rolling without slip, with the body's own
        inertia and ``wheel_inertia`` (the physical and MuJoCo plants' model; docs/design.md#the-lqr-on-two-motors).
    wheel_inertia : float
        kg m^2 per wheel with its motor, for ``lqr_model="no_slip"``.
    design_period : float
        s. For ``lqr_model="no_slip"``: > 0, the discrete-time LQR of the model sampled with this zero-order
        hold (the control period; stable in sample whatever the weights); 0, the continuous-time one.
    """

    lookahead: float = 0.1
    feedforward: bool = True
    derivative_filter: float = 0.1
    lqr_model: str = "eq22"
    wheel_inertia: float = 0.0
    design_period: float = 0.0

    def __post_init__(self) -> None:
        _positive(self, "lookahead", "derivative_filter")
        _require(
            self.lqr_model in LQR_MODELS,
            f"ControllerConfig.lqr_model must be one of {list(LQR_MODELS)}, got {self.lqr_model!r}",
        )
        _require(
            isinstance(self.wheel_inertia, (int, float))
            and math.isfinite(self.wheel_inertia)
            and self.wheel_inertia >= 0,
            f"ControllerConfig.wheel_inertia must be a finite number >= 0, got {self.wheel_inertia!r}",
        )
        _require(
            isinstance(self.design_period, (int, float))
            and math.isfinite(self.design_period)
            and self.design_period >= 0,
            f"ControllerConfig.design_period must be a finite number >= 0, got {self.design_period!r}",
        )


@dataclass(frozen=True)
class SimConfig:
    """Time discretisation, cost and divergence rule (docs/design.md#cost-and-metrics).

    Attributes
    ----------
    dt : float
        Control period and integration step, s. The controller is sampled
        (zero-order hold); the plant is integrated exactly between samples (see
        :mod:`wmr_gym.model`). 0.02 s keeps the S-shape cost within 2 % of a
        1 ms solve_ivp reference (see ``python -m wmr_gym.bench``).
    mse_weights : tuple of 3 floats
        Weights of MSE(e_x), MSE(e_y), MSE(e_theta) in the cost.
    effort_weight : float
        Weight of the optional control-effort term mean(|u|^2) / 4 (off: 0).
    max_position_error : float
        A run whose position error exceeds this, m, is declared diverged.
    max_control : float
        A run whose |u| entries exceed this (N or N m) is declared diverged.
    runaway : bool
        Whether the runaway rule holds (on by default; problems defined before it, the study's,
        turn it off: docs/design.md#cost-and-metrics).
    runaway_ratio, runaway_speed, runaway_turn_rate : float
        The runaway rule (:meth:`runaway_bounds`): a run whose body speed |V| exceeds
        ``runaway_ratio`` times its reference's peak speed plus ``runaway_speed`` (m/s), or whose
        turn rate |omega| exceeds ``runaway_ratio`` times the reference's peak turn rate plus
        ``runaway_turn_rate`` (rad/s), has left any physical range and is declared diverged,
        though its position error and inputs are within bounds (a robot spinning on the spot).
    """

    dt: float = 0.02
    mse_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    effort_weight: float = 0.0
    max_position_error: float = 2.0
    max_control: float = 1.0e4
    runaway: bool = True
    runaway_ratio: float = 10.0
    runaway_speed: float = 1.0
    runaway_turn_rate: float = 2.0 * math.pi

    def __post_init__(self) -> None:
        _positive(
            self, "dt", "max_position_error", "max_control", "runaway_ratio", "runaway_speed", "runaway_turn_rate"
        )
        _require(self.dt <= 0.5, f"SimConfig.dt must be <= 0.5 s, got {self.dt!r}")
        _require(isinstance(self.runaway, bool), f"SimConfig.runaway must be True or False, got {self.runaway!r}")
        _non_negative(self, "effort_weight")
        w = tuple(self.mse_weights)
        _require(
            len(w) == 3 and all(isinstance(x, (int, float)) and math.isfinite(x) and x >= 0 for x in w),
            f"SimConfig.mse_weights must be 3 finite numbers >= 0, got {self.mse_weights!r}",
        )
        object.__setattr__(self, "mse_weights", tuple(float(x) for x in w))

    def runaway_bounds(self, refs) -> np.ndarray:
        """The runaway rule's bounds, (m, 2) on |V| (m/s) and |omega| (rad/s), of m references sampled as
        ``refs`` (m, T, 5) [X_d, Y_d, theta_d, v_d, omega_d]: ``runaway_ratio`` times each reference's peak speed
        and turn rate plus a margin. The margins keep a healthy start-up transient (a turn onto the path from
        rest) inside them; ten times what the reference asks is no tracking any more."""
        refs = np.asarray(refs, dtype=float)
        if not self.runaway:
            return np.full((refs.shape[0], 2), np.inf)
        peaks = np.abs(refs[:, :, 3:5]).max(axis=1) if refs.shape[1] else np.zeros((refs.shape[0], 2))
        return self.runaway_ratio * peaks + np.array([self.runaway_speed, self.runaway_turn_rate])

    @property
    def worst_tracking_cost(self) -> float:
        """An upper bound of the cost of any run that did not diverge.

        Errors of a surviving run are bounded by ``max_position_error`` (position)
        and pi (wrapped heading), and its inputs by ``max_control``.
        """
        wx, wy, wt = self.mse_weights
        b = self.max_position_error
        return wx * b * b + wy * b * b + wt * math.pi**2 + self.effort_weight * self.max_control**2


def check_config_kwargs(cls: type, kwargs: dict) -> None:
    """Raise a ValueError listing the valid fields if ``kwargs`` has unknown ones."""
    valid = [f.name for f in fields(cls)]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise ValueError(f"unknown {cls.__name__} field(s) {unknown}; valid fields: {valid}")
