"""The compiler backend: numba if it is there, and the choice between the two simulators.

Two backends run the same closed loop (see :mod:`wmr_gym.simulator`):

* ``"compiled"`` (the default): one numba kernel runs every control step of every
  run (:mod:`wmr_gym.kernels`); the controllers' laws give their step functions
  and packed per-run parameters (:class:`wmr_gym.controllers.base.LawKernel`).
* ``"numpy"``: the readable reference, vectorised over the runs with one Python
  iteration per control step.

:func:`resolve_backend` turns a request (``None``, ``"compiled"``, ``"numpy"``) into
the backend that runs. ``WMRTRACK_BACKEND=numpy`` in the environment makes the
numpy path the default (an explicit ``backend=`` argument still wins, so the tests
can compare the two). If numba is missing or a kernel fails to compile, a warning says so
once and the numpy path runs: ``import wmr_gym`` never fails for want of numba.

:func:`kernel` is the decorator for the jitted pieces (a law's step function and
its helpers): ``numba.njit(cache=True)`` with compilation deferred to first use,
or the plain Python function when numba is absent. Every kernel is cached in a
directory named by the hash of the package's sources (:func:`kernel_cache_dir`),
so that a change to a helper in another file never loads stale machine code.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from collections.abc import Callable
from pathlib import Path

__all__ = [
    "BACKENDS",
    "HAVE_NUMBA",
    "kernel",
    "fixed",
    "resolve_backend",
    "disable_compiled",
    "call_compiled",
    "compiled_available",
    "cache_is_cold",
    "announce_compile",
    "compile_function",
    "kernel_cache_dir",
    "sources_fingerprint",
]

BACKENDS = ("compiled", "numpy")
ENV_VAR = "WMRTRACK_BACKEND"

try:  # pragma: no cover - exercised by the environment, not by a test branch
    import numba as _numba

    HAVE_NUMBA = True
    _IMPORT_ERROR: str | None = None
except Exception as exc:  # pragma: no cover - numba missing or broken
    _numba = None
    HAVE_NUMBA = False
    _IMPORT_ERROR = f"{type(exc).__name__}: {exc}"

_disabled_reason: str | None = None if HAVE_NUMBA else f"numba could not be imported ({_IMPORT_ERROR})"
_warned = False


#: Options of every compiled function: cached on disk; IEEE division (x / 0 is inf or NaN, as
#: in numpy, so a diverging run is scored, not raised).
KERNEL_OPTIONS = {"cache": True, "error_model": "numpy"}


_FINGERPRINT: str | None = None


def sources_fingerprint() -> str:
    """SHA-1 (16 hex digits) of this package's Python sources, their paths and bytes (computed once)."""
    global _FINGERPRINT
    if _FINGERPRINT is None:
        root = Path(__file__).resolve().parent
        digest = hashlib.sha1()
        for path in sorted(root.rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
        _FINGERPRINT = digest.hexdigest()[:16]
    return _FINGERPRINT


def kernel_cache_dir() -> Path:
    """Where numba caches this package's kernels: a directory named by :func:`sources_fingerprint`.

    numba checks a cached kernel against its own file's time stamp only ("cache invalidation fails to
    recognize changes in functions defined in a different file", numba's docs): a law's kernel that
    inlines a helper of another file (the fractional memory's step, say) would load its old machine code
    after that helper changed. One directory per version of the sources compiles a changed package
    afresh. Under ``$NUMBA_CACHE_DIR`` if set, else ``$WMRTRACK_CACHE/numba`` (default
    ``~/.cache/wmrtrack/numba``).
    """
    custom = os.environ.get("NUMBA_CACHE_DIR")
    root = Path(custom) if custom else Path(os.environ.get("WMRTRACK_CACHE", Path.home() / ".cache" / "wmrtrack"))
    return (root if custom else root / "numba") / f"wmrtrack-{sources_fingerprint()}"


def compile_function(f: Callable, *signature, **options):
    """``numba.njit(*signature, **KERNEL_OPTIONS, **options)(f)``, its disk cache in :func:`kernel_cache_dir`.

    numba picks a function's cache directory when it is decorated, from ``numba.config.CACHE_DIR``; that
    setting is this package's only for the decoration and is restored at once (other code's caches stay
    where numba puts them).
    """
    config = _numba.core.config
    saved = config.CACHE_DIR
    config.CACHE_DIR = str(kernel_cache_dir())
    try:
        return _numba.njit(*signature, **{**KERNEL_OPTIONS, **options})(f)
    finally:
        config.CACHE_DIR = saved


def kernel(fn: Callable | None = None, **options):
    """Mark a function as compiled code (:func:`compile_function`), compiled on first use.

    Without numba the function is returned as it is (the numpy backend never calls it). A law's step function
    is decorated with it (``@kernel`` or ``@kernel(inline="always")``), and cached on disk in
    :func:`kernel_cache_dir`.

    Parameters
    ----------
    fn : callable, optional
        The function; None when the decorator is called with options.
    **options
        numba's ``njit`` options (``inline="always"``, say), over :data:`KERNEL_OPTIONS`.

    Returns
    -------
    callable
        The compiled dispatcher, or a decorator that makes one when ``fn`` is None.
    """

    def wrap(f: Callable):
        if _numba is None:
            return f
        return compile_function(f, **options)

    return wrap if fn is None else wrap(fn)


@kernel(inline="always")
def fixed(x):
    """A law's packed constant that no tuned parameter moves (the fractional memory's mode constants, the
    robot model inside a law): the identity in the compiled kernels. The complex twins of the kernels
    (:mod:`wmr_gym.gradients.complex_step`) read its real part, so that a product with it costs two real
    multiplications, not a complex product. Marking a constant that does depend on the parameters would
    drop its derivative: the gradient oracle test (central differences) catches that."""
    return x


def call_compiled(f: Callable, *args):
    """``f(*args)``, compiled when the compiled backend works, else ``f``'s Python function.

    For a :func:`kernel` that the numpy path calls too (the fractional memory's weights, say): both run
    the same operations on the same libm, so they give the same bits. A compile failure switches the
    compiled backend off (:func:`disable_compiled`) and runs the Python function.
    """
    if _disabled_reason is None:
        try:
            return f(*args)
        except _numba.core.errors.NumbaError as exc:
            disable_compiled(f"{getattr(f, '__name__', f)} did not compile: {type(exc).__name__}")
    return getattr(f, "py_func", f)(*args)


def disable_compiled(reason: str) -> None:
    """Switch the compiled backend off for this process (after a compile failure), with one warning."""
    global _disabled_reason
    _disabled_reason = reason
    _warn_once()


def _warn_once() -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(
            f"wmr_gym: the compiled simulator is unavailable ({_disabled_reason}); running the numpy path "
            "(same results, ~50-500x slower). Install numba to get the compiled loop.",
            RuntimeWarning,
            stacklevel=3,
        )


def compiled_available() -> bool:
    """Whether the compiled backend can run in this process."""
    return _disabled_reason is None


def resolve_backend(backend: str | None) -> str:
    """The backend that runs for a request: ``None`` (default), ``"compiled"`` or ``"numpy"``.

    ``None`` means ``$WMRTRACK_BACKEND`` if set, else ``"compiled"``. A request for
    ``"compiled"`` that cannot be met (numba missing or failing) warns once and
    gives ``"numpy"``.
    """
    if backend is None:
        backend = os.environ.get(ENV_VAR, "").strip().lower() or "compiled"
        if backend not in BACKENDS:
            raise ValueError(f"{ENV_VAR}={backend!r} is not a backend; valid: {list(BACKENDS)}")
    elif backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {list(BACKENDS)}")
    if backend == "compiled" and _disabled_reason is not None:
        _warn_once()
        return "numpy"
    return backend


#: The loop kernel's source, relative to this package (its numba cache tells a cold install from a warm one).
KERNEL_MODULE = "loops/compiled.py"
#: Seconds the first compile of the default controller's kernels takes on the project's 2-core machine.
FIRST_COMPILE_SECONDS = 25


def cache_is_cold() -> bool:
    """Whether numba's on-disk cache of this package's kernels is empty (the next run compiles them)."""
    if _numba is None or _disabled_reason is not None:
        return False
    where = kernel_cache_dir()
    return not any(where.glob(f"**/{Path(KERNEL_MODULE).stem}.*.nbi"))


def announce_compile(stream=None) -> bool:
    """Say once, before the first compile, that it is coming and about how long it takes; True if it said so."""
    import sys

    if not cache_is_cold():
        return False
    print(
        f"compiling the simulator's kernels (once per version of the code, about {FIRST_COMPILE_SECONDS} s on 2 cores; "
        "later runs load them from the cache) ...",
        file=stream or sys.stderr,
        flush=True,
    )
    return True
