"""Plant variation sampled per episode: scenarios for robust tuning.

A :class:`ScenarioDistribution` gives, for each varied quantity, a uniform range
[low, high] (equal ends: fixed). :meth:`ScenarioDistribution.sample` draws a
:class:`Scenario` (a :class:`PlantOptions` and an initial pose offset, plus the
seed of its sensor noise) from a numpy Generator, so a scenario is a pure
function of the episode's seed. Presets: ``"nominal"`` (no variation) and
``"robust"``:

================== ============================== =========================================
quantity           robust range                   why
================== ============================== =========================================
mass factor        [0.8, 1.5]                     payload up to +50 %, a lighter build -20 %
inertia factor     [0.8, 1.3]                     payload off the axle
friction factor    [0.5, 2.0]                     floor and bearing wear
torque limit       60 N m                         a motor limit below the start-up peak
pose noise sd      1 mm (m and rad)               odometry / localisation jitter
velocity noise sd  0.005 (m/s, rad/s)             encoder quantisation
disturbance torque [-0.5, 0.5] N m                a slope, a drag
initial offset     +-2 cm in X and Y, +-0.05 rad  the robot is put down by hand
================== ============================== =========================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from wmr_gym.config import PlantOptions, check_config_kwargs

__all__ = ["Scenario", "ScenarioDistribution", "SCENARIO_PRESETS", "UNSEEN_SCENARIO_SEED", "make_scenarios"]

#: The seed of the scenarios a tuned controller is tested on: never seen in tuning, which draws from small seeds.
UNSEEN_SCENARIO_SEED = 10_000

Range = tuple[float, float]


@dataclass(frozen=True)
class Scenario:
    """One sampled plant: options, initial pose offset [dX, dY, dtheta], noise seed."""

    plant: PlantOptions
    initial_offset: tuple[float, float, float]
    noise_seed: int


def _check_range(name: str, r, low: float, *, strict: bool = False) -> Range:
    try:
        lo, hi = (float(r[0]), float(r[1]))
    except (TypeError, IndexError, ValueError):
        raise ValueError(f"ScenarioDistribution.{name} must be a (low, high) pair, got {r!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ValueError(f"ScenarioDistribution.{name} must be finite with low <= high, got {r!r}")
    if lo < low or (strict and lo <= low):
        raise ValueError(f"ScenarioDistribution.{name} must be {'>' if strict else '>='} {low}, got {r!r}")
    return lo, hi


@dataclass(frozen=True)
class ScenarioDistribution:
    """Uniform ranges of plant variation (see the module docstring for the robust preset).

    ``torque_limit`` is None (no saturation) or a (low, high) range in N m.
    Out-of-range values (a negative factor, a noise sd < 0) raise ValueError.
    """

    mass_factor: Range = (1.0, 1.0)
    inertia_factor: Range = (1.0, 1.0)
    friction_factor: Range = (1.0, 1.0)
    torque_limit: Range | None = None
    pose_noise_sd: Range = (0.0, 0.0)
    velocity_noise_sd: Range = (0.0, 0.0)
    disturbance_torque: Range = (0.0, 0.0)
    offset_xy: Range = (0.0, 0.0)
    offset_theta: Range = (0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("mass_factor", "inertia_factor"):
            object.__setattr__(self, name, _check_range(name, getattr(self, name), 0.0, strict=True))
        for name in ("friction_factor", "pose_noise_sd", "velocity_noise_sd"):
            object.__setattr__(self, name, _check_range(name, getattr(self, name), 0.0))
        for name in ("disturbance_torque", "offset_xy", "offset_theta"):
            object.__setattr__(self, name, _check_range(name, getattr(self, name), -math.inf))
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit", _check_range("torque_limit", self.torque_limit, 0.0, strict=True))

    @property
    def varies(self) -> bool:
        return (
            any(
                getattr(self, f.name) is not None and getattr(self, f.name)[0] != getattr(self, f.name)[1]
                for f in fields(self)
            )
            or self.torque_limit is not None
        )

    def sample(self, rng: np.random.Generator) -> Scenario:
        """Draw one scenario; consumes a fixed number of draws, whatever the ranges."""
        u = rng.random(10)

        def pick(r: Range, x: float) -> float:
            return float(r[0] + (r[1] - r[0]) * x)

        torque = None if self.torque_limit is None else pick(self.torque_limit, u[3])
        plant = PlantOptions(
            mass_factor=pick(self.mass_factor, u[0]),
            inertia_factor=pick(self.inertia_factor, u[1]),
            friction_factor=pick(self.friction_factor, u[2]),
            torque_limit=torque,
            pose_noise_sd=pick(self.pose_noise_sd, u[4]),
            velocity_noise_sd=pick(self.velocity_noise_sd, u[5]),
            disturbance_torque=pick(self.disturbance_torque, u[6]),
        )
        offset = (pick(self.offset_xy, u[7]), pick(self.offset_xy, u[8]), pick(self.offset_theta, u[9]))
        return Scenario(plant=plant, initial_offset=offset, noise_seed=int(rng.integers(2**63 - 1)))


SCENARIO_PRESETS: dict[str, ScenarioDistribution] = {
    "nominal": ScenarioDistribution(),
    "robust": ScenarioDistribution(
        mass_factor=(0.8, 1.5),
        inertia_factor=(0.8, 1.3),
        friction_factor=(0.5, 2.0),
        torque_limit=(60.0, 60.0),
        pose_noise_sd=(1e-3, 1e-3),
        velocity_noise_sd=(5e-3, 5e-3),
        disturbance_torque=(-0.5, 0.5),
        offset_xy=(-0.02, 0.02),
        offset_theta=(-0.05, 0.05),
    ),
}


def make_scenarios(spec: str | ScenarioDistribution | dict | None) -> ScenarioDistribution:
    """A distribution of plant scenarios from a preset name, a ScenarioDistribution or a dict of its fields.

    Parameters
    ----------
    spec : str, ScenarioDistribution, dict or None
        A key of :data:`SCENARIO_PRESETS` (``"nominal"``, ``"robust"``, ...), a distribution (returned as it is),
        a dict of :class:`ScenarioDistribution`'s fields, or None (the nominal robot).

    Returns
    -------
    ScenarioDistribution

    Raises
    ------
    ValueError
        For an unknown preset or field.

    Examples
    --------
    >>> make_scenarios("robust").mass_factor
    (0.8, 1.5)
    >>> make_scenarios({"mass_factor": (0.9, 1.1)}).mass_factor
    (0.9, 1.1)
    """
    if spec is None:
        return SCENARIO_PRESETS["nominal"]
    if isinstance(spec, ScenarioDistribution):
        return spec
    if isinstance(spec, str):
        if spec not in SCENARIO_PRESETS:
            raise ValueError(f"unknown scenario preset {spec!r}; presets: {list(SCENARIO_PRESETS)}")
        return SCENARIO_PRESETS[spec]
    if isinstance(spec, dict):
        check_config_kwargs(ScenarioDistribution, spec)
        return ScenarioDistribution(**spec)
    raise ValueError(f"scenarios must be a preset name, a ScenarioDistribution or a dict, got {type(spec).__name__}")
