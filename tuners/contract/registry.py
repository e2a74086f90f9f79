"""The tuner registry, in the manner of Gymnasium's ``register``.

>>> from tuners import make_tuner, available_tuners
>>> tuner = make_tuner("igwo", seed=0, population=20)

A user adds a tuner without editing the harness::

    from tuners import Tuner, register_tuner
    class MyTuner(Tuner):
        name = "mine"
        def _minimize(self, objective, bounds): ...
    register_tuner("mine", MyTuner)

after which ``python -m tuners.compare --tuners mine`` knows it (import the module
that registers it with ``--plugin module``).
"""

from __future__ import annotations

import difflib
import importlib
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path

from tuners.contract.base import Tuner

__all__ = [
    "register_tuner",
    "make_tuner",
    "available_tuners",
    "tuner_class",
    "tuner_version",
    "resolve_tuner",
    "load_plugin",
]

_REGISTRY: dict[str, Callable[..., Tuner]] = {}


def register_tuner(name: str, factory: Callable[..., Tuner], *, overwrite: bool = False) -> None:
    """Register a tuner under ``name``, for ``make_tuner``, ``compare`` and the leaderboard.

    Parameters
    ----------
    name : str
    factory : callable
        ``factory(seed=..., **options) -> Tuner``.
    overwrite : bool
        Replace a tuner of the same name (else that is a ValueError).

    Raises
    ------
    ValueError
        For a name already registered (without ``overwrite``).

    Examples
    --------
    >>> register_tuner("my_random", lambda seed=0, **options: make_tuner("random", seed=seed, **options))
    >>> make_tuner("my_random", seed=1).name
    'random'
    """
    if not isinstance(name, str) or not name:
        raise ValueError("a tuner name must be a non-empty string")
    if name in _REGISTRY and not overwrite:
        raise ValueError(f"tuner {name!r} is already registered (pass overwrite=True to replace it)")
    _REGISTRY[name] = factory


def available_tuners() -> tuple[str, ...]:
    """Names of the registered tuners, sorted.

    Returns
    -------
    tuple of str
        Each a name :func:`make_tuner` takes (its extra installed or not: :func:`make_tuner` says which is missing).
    """
    return tuple(sorted(_REGISTRY))


def resolve_tuner(name: str, extra: tuple[str, ...] = ()) -> str:
    """The registered name that ``name`` means: itself, or the one that equals it but for case.

    Parameters
    ----------
    name : str
        What a user typed.
    extra : tuple of str
        More valid names, such as a comparison's variant labels.

    Returns
    -------
    str
        The registered (or extra) name.

    Raises
    ------
    ValueError
        For no match, naming the closest names ("did you mean") and every valid one.

    Examples
    --------
    >>> resolve_tuner("IGWO")
    'igwo'
    >>> resolve_tuner("igwo2", extra=("igwo2",))
    'igwo2'
    """
    valid = (*available_tuners(), *extra)
    if name in valid:
        return name
    folded = [v for v in valid if isinstance(name, str) and v.lower() == name.lower()]
    if len(folded) == 1:
        return folded[0]
    close = difflib.get_close_matches(str(name).lower(), [v.lower() for v in valid], n=3, cutoff=0.6)
    hint = (
        f"; did you mean {' or '.join(repr(next(v for v in valid if v.lower() == c)) for c in close)}?" if close else ""
    )
    raise ValueError(f"unknown tuner {name!r}{hint} (available: {', '.join(valid)})")


def tuner_class(name: str) -> Callable[..., Tuner]:
    """The factory registered under ``name``.

    Parameters
    ----------
    name : str
        A registered tuner, case-insensitive (:func:`resolve_tuner`).

    Returns
    -------
    callable
        ``factory(seed=..., **options) -> Tuner``: the tuner's class for the built-ins.

    Raises
    ------
    ValueError
        For an unknown name (:func:`resolve_tuner`'s message).
    """
    return _REGISTRY[resolve_tuner(name)]


def tuner_version(name: str) -> int:
    """The method version (:attr:`Tuner.version`) of the tuner registered under ``name``; 1 for a name that is not
    registered (a reference algorithm of a benchmark) or a factory that does not say."""
    factory = _REGISTRY.get(name)
    return int(getattr(factory, "version", 1)) if factory is not None else 1


def make_tuner(name: str, seed: int = 0, **options) -> Tuner:
    """Build the tuner registered under ``name``.

    Parameters
    ----------
    name : str
        A registered tuner (``tuners.available_tuners()``).
    seed : int
        Every random choice of the tuner flows from it.
    **options
        The tuner's own options (its ``defaults``).

    Returns
    -------
    Tuner

    Raises
    ------
    ValueError
        For an unknown name (with the closest registered one) or an unknown option.
    ImportError
        For a tuner whose extra is not installed (naming the extra).

    Examples
    --------
    >>> import numpy as np
    >>> tuner = make_tuner("random", seed=0)
    >>> tuner.minimize(lambda x: (x**2).sum(axis=1), np.array([[-1.0, 1.0]] * 2), budget=32).evaluations
    32
    """
    return tuner_class(name)(seed=seed, **options)


def load_plugin(plugin: str) -> str:
    """Import a module that registers tuners: a module name, or the path of a ``.py`` file.

    Returns the plugin as worker processes should load it (a file path made
    absolute). Loading the same plugin twice does nothing.
    """
    if plugin.endswith(".py"):
        path = Path(plugin).resolve()
        if not path.is_file():
            raise ImportError(f"no plugin file {path}")
        name = f"tuners_plugin_{path.stem}"
        if name not in sys.modules:
            spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[name]
                raise
        return str(path)
    importlib.import_module(plugin)
    return plugin
