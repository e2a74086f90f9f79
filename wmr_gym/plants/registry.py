"""Plants as registered specs, the way controllers are (``docs/design.md#plants``).

>>> import wmr_gym
>>> wmr_gym.available_plants()[:2]
('paper', 'physical')
>>> objective = wmr_gym.make_objective("circle", plant="physical")

Adding a plant is one file (its :class:`~wmr_gym.plants.base.PlantStep`, with a compiled
``kernel`` if it can have one) and one :func:`register_plant` call.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields

from wmr_gym.config import DEFAULT_PLANT, PlantOptions, RobotParams, install_plant_check
from wmr_gym.plants.base import PlantSpec, PlantStep, plants_of

__all__ = [
    "register_plant",
    "plant_spec",
    "available_plants",
    "plant_step",
    "coerce_model_params",
    "DEFAULT_PLANT",
    "COMMANDS",
]

_REGISTRY: dict[str, PlantSpec] = {}


#: What every controller commands (``u``, in this order); a plant's inputs must be among them.
COMMANDS: tuple[str, ...] = ("F_L", "F_R", "tau_L", "tau_R")


def register_plant(spec: PlantSpec) -> PlantSpec:
    """Register a plant model under ``spec.name``.

    Every controller commands :data:`COMMANDS`; a plant whose inputs are not among them could not be
    driven by any controller here, so it is refused with the commands it may take.

    Parameters
    ----------
    spec : PlantSpec
        Its name, state, inputs and ``make(robot, plant, dt) -> PlantStep``.

    Returns
    -------
    PlantSpec
        The spec, registered.

    Raises
    ------
    ValueError
        For a name already registered, or inputs no controller commands.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from wmr_gym import available_plants, plant_spec
    >>> _ = register_plant(replace(plant_spec("physical"), name="my_physical"))
    >>> "my_physical" in available_plants()
    True
    """
    if not isinstance(spec, PlantSpec):
        raise TypeError(f"register_plant takes a PlantSpec, got {type(spec).__name__}")
    unmapped = [i for i in spec.inputs if i not in COMMANDS]
    if unmapped or not spec.inputs:
        raise ValueError(
            f"plant {spec.name!r}: inputs {unmapped or 'none'} are not among the controllers' commands "
            f"{list(COMMANDS)}; map them in the plant's step"
        )
    if spec.name in _REGISTRY and _REGISTRY[spec.name] is not spec:
        raise ValueError(f"a plant named {spec.name!r} is already registered")
    _REGISTRY[spec.name] = spec
    return spec


def available_plants() -> tuple[str, ...]:
    """The registered plant models' names, in registration order (the paper's first).

    Returns
    -------
    tuple of str
        Each a ``PlantOptions.model`` and a ``plant=`` of :func:`~wmr_gym.make_objective` and ``gym.make``.
    """
    return tuple(_REGISTRY)


def plant_spec(name: str) -> PlantSpec:
    """The spec registered as ``name``.

    Parameters
    ----------
    name : str
        A registered plant model (:func:`available_plants`).

    Returns
    -------
    PlantSpec
        Its inputs (the motors), its parameters' dataclass and how it builds a batch's step.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known ones.
    """
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown plant {name!r}; available: {', '.join(_REGISTRY)}") from None


def coerce_model_params(name: str, value):
    """``PlantOptions.model_params`` checked against the model: None, its dataclass, or a dict of its fields."""
    spec = plant_spec(name)
    if value is None:
        return None
    cls = spec.params_type
    if cls is None:
        raise ValueError(f"plant {name!r} has no parameters of its own; leave model_params=None")
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        known = {f.name for f in fields(cls)}
        bad = sorted(set(value) - known)
        if bad:
            raise ValueError(f"{cls.__name__} has no field(s) {bad}; valid: {sorted(known)}")
        return cls(**value)
    raise ValueError(
        f"model_params of plant {name!r} must be a {cls.__name__} or a dict of its fields, got {type(value).__name__}"
    )


def plant_step(robot: RobotParams, plant: PlantOptions | Sequence[PlantOptions], dt: float) -> PlantStep:
    """The step of one batch's plant: one shared :class:`PlantOptions` or one per run, all of one model."""
    plants = plants_of(plant)
    first = plants[0]
    for p in plants[1:]:
        if p.model != first.model or p.model_params != first.model_params:
            raise ValueError(
                f"one batch runs one plant model: got {first.model!r} and {p.model!r} (or different model_params)"
            )
    return plant_spec(first.model).make(robot, plant, dt)


install_plant_check(coerce_model_params)
