"""Controllers as registered specs: what ``make_objective`` and ``WMRTrack-v0`` tune.

A :class:`ControllerSpec` names a controller, its parameters, their default search
box and the domain the simulator accepts, and says how an (n, k) parameter matrix
becomes a batched :class:`~wmr_gym.controllers.base.Controller` (whose laws give
their compiled kernels, :class:`~wmr_gym.controllers.base.LawKernel`). Specs are
registered by name, in the manner of Gymnasium's ``register``:

>>> import wmr_gym
>>> "kanayama_lqr" in wmr_gym.available_controllers()
True
>>> objective = wmr_gym.make_objective("circle", controller="kanayama_lqr")

Adding a controller is one file (its laws, each with a numpy ``__call__`` and a
compiled ``kernel``) and one :func:`register_controller` call; the simulator is
not edited (``docs/design.md``, "Adding a controller").
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams
from wmr_gym.controllers.base import Controller
from wmr_gym.search_space import SearchSpace, make_search_space

__all__ = [
    "ControllerSpec",
    "Param",
    "Interval",
    "register_controller",
    "controller_spec",
    "available_controllers",
    "DEFAULT_CONTROLLER",
]

#: (params, robot, config) -> Controller; a ``plant_aware`` spec's builder also takes the PlantOptions.
Builder = Callable[..., Controller]
DEFAULT_CONTROLLER = "lqr_fopid"
_INTERVAL = re.compile(r"^\s*([\[(])\s*([^,\s]+)\s*,\s*([^\])\s]+)\s*([\])])\s*$")


@dataclass(frozen=True)
class Interval:
    """A parameter's domain, parsed from text such as ``"[0, 1]"``, ``"[0, inf)"`` or ``"(0, inf)"``."""

    lo: float
    hi: float
    lo_open: bool
    hi_open: bool

    @classmethod
    def parse(cls, text: str) -> Interval:
        m = _INTERVAL.match(text)
        if not m:
            raise ValueError(f"not an interval: {text!r} (write e.g. '[0, 1]', '(0, inf)')")
        lo, hi = float(m.group(2)), float(m.group(3))
        if not lo <= hi:
            raise ValueError(f"empty interval {text!r}")
        return cls(lo, hi, m.group(1) == "(", m.group(4) == ")")

    def contains(self, v: np.ndarray) -> np.ndarray:
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return above & below

    def __str__(self) -> str:
        def num(x: float) -> str:
            return "inf" if x == math.inf else "-inf" if x == -math.inf else f"{x:g}"

        return f"{'(' if self.lo_open else '['}{num(self.lo)}, {num(self.hi)}{')' if self.hi_open else ']'}"


@dataclass(frozen=True)
class Param:
    """One parameter of a controller, in one record: its name, its default search box, its default value, the
    domain the simulator accepts it in (an interval string, ``"[0, 1]"``), whether it is searched on a log scale
    by default, and what it is."""

    name: str
    low: float
    high: float
    default: float
    domain: str = "(-inf, inf)"
    log: bool = False
    doc: str = ""


@dataclass(frozen=True)
class ControllerSpec:
    """A tunable controller of the simulator.

    Attributes
    ----------
    name : str
        Registry key (``controller="..."``).
    label, description : str
        For tables and docs.
    param_names : tuple of str
        The k parameters, in order.
    bounds : tuple of k (lo, hi)
        The default search box.
    default : tuple of k floats
        Reasonable hand-picked values (for a fixed controller, its values).
    domain : tuple of k interval strings
        Where the simulator accepts each parameter (``"[0, 1]"``, ``"(0, inf)"``...).
    build : callable (params (n, k), robot, config) -> Controller
        The batched controller for checked parameters.
    tunable : bool
        False for a fixed controller (the paper's published optimum): evaluated, not tuned.
    log_scale : tuple of str
        Parameters searched on a log scale by default (:mod:`wmr_gym.search_space`); their
        lower bounds must be > 0. Empty: every parameter on a linear scale.
    gradient : bool
        False for a compiled controller whose laws have no exact-gradient twin (MPPI: its sampled noise
        and softmax are not written for complex numbers): ``value_and_grad`` then refuses it.
    plant_aware : bool
        True for a controller that predicts with the plant it drives (the NMPC): ``build`` then takes the
        problem's :class:`~wmr_gym.config.PlantOptions` as a fourth argument (its model and motor limits,
        the nominal robot's; never a scenario's draws).
    docs : tuple of str
        What each parameter is (empty, or one a parameter). :meth:`from_params` builds a spec from
        :class:`Param` records, and :attr:`params` gives them back.
    """

    name: str
    label: str
    description: str
    param_names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    default: tuple[float, ...]
    domain: tuple[str, ...]
    build: Builder
    tunable: bool = True
    log_scale: tuple[str, ...] = ()
    gradient: bool = True
    plant_aware: bool = False
    docs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        k = len(self.param_names)
        if len(set(self.param_names)) != k:
            raise ValueError(f"controller {self.name!r}: parameter names repeat: {self.param_names}")
        if self.docs and len(self.docs) != k:
            raise ValueError(f"controller {self.name!r}: docs needs {k} entries, one per parameter")
        for field_name in ("bounds", "default", "domain"):
            if len(getattr(self, field_name)) != k:
                raise ValueError(f"controller {self.name!r}: {field_name} needs {k} entries, one per parameter")
        intervals = tuple(Interval.parse(d) for d in self.domain)
        object.__setattr__(self, "_intervals", intervals)
        object.__setattr__(self, "_lo", np.array([iv.lo for iv in intervals]))
        object.__setattr__(self, "_hi", np.array([iv.hi for iv in intervals]))
        object.__setattr__(self, "_lo_open", np.array([iv.lo_open for iv in intervals]))
        object.__setattr__(self, "_hi_open", np.array([iv.hi_open for iv in intervals]))
        # closed bounds equivalent on finite values: p > lo is p >= the next float above lo
        lo, hi, lo_open, hi_open = (getattr(self, f"_{n}") for n in ("lo", "hi", "lo_open", "hi_open"))
        object.__setattr__(self, "_lo_closed", np.where(lo_open, np.nextafter(lo, np.inf), lo))
        object.__setattr__(self, "_hi_closed", np.where(hi_open, np.nextafter(hi, -np.inf), hi))
        self.check_bounds(self.bounds)
        self.check_params(np.array(self.default)[None], name=f"{self.name} default")
        try:
            self.search_space(self.bounds, self.log_scale)
        except ValueError as exc:
            raise ValueError(f"controller {self.name!r}: {exc}") from None

    @classmethod
    def from_params(cls, name: str, label: str, description: str, params: Sequence[Param], build: Builder,
                    **options) -> ControllerSpec:  # fmt: skip
        """The spec of ``params`` (one :class:`Param` a parameter), the other fields as keywords."""
        ps = tuple(params)
        return cls(
            name=name,
            label=label,
            description=description,
            param_names=tuple(p.name for p in ps),
            bounds=tuple((float(p.low), float(p.high)) for p in ps),
            default=tuple(float(p.default) for p in ps),
            domain=tuple(p.domain for p in ps),
            build=build,
            log_scale=tuple(p.name for p in ps if p.log),
            docs=tuple(p.doc for p in ps),
            **options,
        )

    @property
    def params(self) -> tuple[Param, ...]:
        """The parameters as :class:`Param` records (the same content as the parallel tuples)."""
        docs = self.docs or ("",) * self.dim
        return tuple(
            Param(n, lo, hi, d, dom, n in self.log_scale, doc)
            for n, (lo, hi), d, dom, doc in zip(
                self.param_names, self.bounds, self.default, self.domain, docs, strict=True
            )  # fmt: skip
        )

    @property
    def dim(self) -> int:
        return len(self.param_names)

    @property
    def intervals(self) -> tuple[Interval, ...]:
        return self._intervals  # type: ignore[attr-defined]

    def check_bounds(self, bounds) -> np.ndarray:
        """Validate a search box (k, 2): finite, lower < upper, inside the domain. Returns it as floats."""
        b = np.array(bounds, dtype=float)
        if b.shape != (self.dim, 2):
            raise ValueError(f"{self.name} bounds must have shape ({self.dim}, 2), got {b.shape}")
        bad = [self.param_names[i] for i in range(self.dim) if not (np.isfinite(b[i]).all() and b[i, 0] < b[i, 1])]
        if bad:
            raise ValueError(f"{self.name} bounds must be finite with lower < upper; bad entries: {bad}")
        outside = [
            f"{name} {tuple(b[i])} not within {iv}"
            for i, (name, iv) in enumerate(zip(self.param_names, self.intervals, strict=True))
            if not iv.contains(b[i]).all()
        ]
        if outside:
            raise ValueError(f"{self.name} bounds outside the controller's domain: {'; '.join(outside)}")
        return b

    def search_space(self, bounds=None, log_scale=None) -> SearchSpace:
        """The box tuners search: ``bounds`` (default: the spec's) and ``log_scale`` (default: the spec's).

        ``log_scale`` names parameters (or gives one bool per parameter); a log-scale parameter
        whose lower bound is 0 or below raises ValueError naming it.
        """
        b = self.check_bounds(self.bounds if bounds is None else bounds)
        return make_search_space(self.param_names, b, self.log_scale if log_scale is None else log_scale)

    def check_params(self, params, bounds=None, *, name: str = "params") -> np.ndarray:
        """Return ``params`` as an (n, k) float array, or raise ValueError naming the bad entries.

        Wrong width names the expected parameters; non-finite entries and entries
        outside the domain are listed (row, name, value); with ``bounds``, so are
        entries outside them.
        """
        p = np.array(params, dtype=float)
        if p.ndim == 1:
            p = p[None, :]
        if p.ndim != 2 or p.shape[1] != self.dim:
            raise ValueError(
                f"{name} must have shape (n, {self.dim}) for controller {self.name!r} "
                f"({', '.join(self.param_names)}), got {np.shape(params)}"
            )
        finite = np.isfinite(p)
        if not finite.all():
            bad = np.argwhere(~finite)
            where = ", ".join(f"[{r}, {self.param_names[c]}]={p[r, c]}" for r, c in bad[:10])
            raise ValueError(f"{name} has non-finite entries: {where}")
        inside = (p >= self._lo_closed) & (p <= self._hi_closed)  # type: ignore[attr-defined]  # finite p only
        if not inside.all():
            out = np.argwhere(~inside)
            where = ", ".join(
                f"[{r}, {self.param_names[c]}]={p[r, c]:.6g} not in {self.intervals[c]}" for r, c in out[:10]
            )
            raise ValueError(f"{name} outside the controller's domain: {where}")
        if bounds is not None:
            b = np.asarray(bounds, dtype=float)
            out = np.argwhere((p < b[:, 0]) | (p > b[:, 1]))
            if out.size:
                where = ", ".join(f"[{r}, {self.param_names[c]}]={p[r, c]:.6g}" for r, c in out[:10])
                raise ValueError(f"{name} outside the bounds: {where}")
        return p

    @functools.cached_property
    def compiled(self) -> bool:
        """Whether the controller runs in the compiled loop (its laws have compiled forms); else numpy only.

        Found once per spec by building its default controller (cached: ``value_and_grad`` asks on every call)."""
        try:
            ctrl = self.controller(np.array(self.default)[None])
        except ImportError:  # an optional dependency missing (the NMPC's CasADi)
            return False
        if hasattr(ctrl, "preview"):  # a law that plans ahead (MPPI) packs the reference: a still one will do
            ctrl.preview(np.zeros((2, 5)))
        return ctrl.kernels(dt=0.02, horizon=1.0, x=np.zeros((1, 4))) is not None

    @property
    def differentiable(self) -> bool:
        """Whether ``value_and_grad`` gives this controller's exact gradient: tunable, and compiled (the complex
        twins of its laws are made from their compiled forms: :mod:`wmr_gym.gradients.complex_step`), and
        not marked ``gradient=False``."""
        return self.tunable and self.gradient and self.compiled

    def controller(self, params, robot: RobotParams | None = None, config: ControllerConfig | None = None,
                   plant: PlantOptions | None = None):  # fmt: skip
        """The batched :class:`Controller` of (n, k) parameters (checked first); ``plant`` reaches a
        ``plant_aware`` builder (None: the paper's plant)."""
        args = (self.check_params(params), robot or RobotParams(), config or ControllerConfig())
        return self.build(*args, plant or PlantOptions()) if self.plant_aware else self.build(*args)


_REGISTRY: dict[str, ControllerSpec] = {}


def register_controller(spec: ControllerSpec, *, overwrite: bool = False) -> None:
    """Add a controller to the registry, for every problem, env and tuner to use by name.

    Parameters
    ----------
    spec : ControllerSpec
        Its name, parameters, box, defaults and ``build(params, robot, config) -> Controller``.
    overwrite : bool
        Replace a controller of the same name (else that is a ValueError).

    Raises
    ------
    ValueError
        For a name already registered (without ``overwrite``) or a spec whose default fails to build.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from wmr_gym import available_controllers, controller_spec
    >>> register_controller(replace(controller_spec("bsc_fopid"), name="my_bsc"), overwrite=True)
    >>> "my_bsc" in available_controllers()
    True
    """
    if not isinstance(spec, ControllerSpec):
        raise TypeError(f"register_controller takes a ControllerSpec, got {type(spec).__name__}")
    if spec.name in _REGISTRY and not overwrite:
        raise ValueError(f"controller {spec.name!r} is already registered (pass overwrite=True to replace it)")
    _REGISTRY[spec.name] = spec


def available_controllers() -> tuple[str, ...]:
    """Names of the registered controllers, in registration order (the built-ins first).

    Returns
    -------
    tuple of str
        Each a name :func:`controller_spec`, ``make_objective(controller=...)`` and ``gym.make`` take.
    """
    return tuple(_REGISTRY)


def controller_spec(name: str | ControllerSpec) -> ControllerSpec:
    """The registered spec of ``name`` (a spec is returned as it is).

    Parameters
    ----------
    name : str or ControllerSpec
        A registered controller's name, or a spec (returned unchanged).

    Returns
    -------
    ControllerSpec
        Its parameters (``spec.params``: one :class:`~wmr_gym.controllers.registry.Param` each), default box and
        builder.

    Raises
    ------
    ValueError
        For a name that is not registered; the message lists the registered ones.

    Examples
    --------
    >>> spec = controller_spec("lqr_fopid")
    >>> spec.param_names[:5]
    ('kp', 'ki', 'kd', 'lambda', 'mu')
    >>> len(spec.params)
    11
    """
    if isinstance(name, ControllerSpec):
        return name
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ValueError(f"unknown controller {name!r}; available controllers: {list(available_controllers())}")
    return _REGISTRY[name]


def check_differentiable(spec) -> None:
    """ValueError naming the differentiable controllers when ``spec`` has no exact gradient."""
    if not spec.differentiable:
        ok = [name for name in available_controllers() if controller_spec(name).differentiable]
        raise ValueError(
            f"controller {spec.name!r} has no exact gradient (its laws have no compiled form or no complex twin, or "
            "it is not tuned); "
            f"differentiable controllers: {', '.join(ok)}"
        )
