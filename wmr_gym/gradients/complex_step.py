"""The compiled loop and its laws, rewritten for complex numbers: exact derivatives by the complex step.

For an analytic f, ``f(x + i h) = f(x) + i h f'(x) + O(h^2)``, so ``Im f(x + i h) / h``
is f'(x) to machine precision for a tiny h (1e-30 here): no subtraction, hence no
cancellation, unlike a finite difference (Squire and Trapp 1998; Martins et al.
2003). The closed loop is analytic in its per-run constants almost everywhere
(the exceptions are saturation switching, divergence and the angle wrap, where
the rewrite takes the branch of the real part: a one-sided derivative).

The rewrite is made from the float kernels' own source (``ast``), so no law is
written a second time by hand:

* ``math.cos``, ``sin``, ``atan``, ``exp`` (and ``np.cos``, ``np.sin``, ``np.arctan``, ``np.exp``)
  become first-order twins, ``f(x + iy) = f(x) + i y f'(x)``: exact for the step's y ~ 1e-30 and one real
  evaluation of f and f' each; ``math.atan2`` the complex-step-safe ``_cs_atan2``; the other ``math``
  calls their numpy twins (numba's ``np.tan`` and the like take complex scalars);
* every operand of a comparison is taken by its real part (``_re``), and so are
  ``int(...)`` and the modulo's divisor, so every branch is the float kernel's;
* ``abs``, ``max`` and ``min`` choose by the real part (``_cs_abs`` keeps the sign
  analytic: ``-z`` where ``Re z < 0``);
* arrays made inside a kernel (``np.empty``, ``np.zeros``) are complex;
* a call of another compiled kernel calls its rewritten twin, and the loop calls
  the two laws of the controller and the plant model's step directly (one specialised
  loop per triple), every twin inlined into the run;
* products and quotients are first-order (``_cs_mul``, ``_cs_div``: the dropped terms are
  O(h^2)), chosen by the operands' types, so a real operand costs two real operations;
  a packed constant the law reads through :func:`wmr_gym.jit.fixed` (no parameter moves
  it) is read by its real part, and a law's rows that no direction moves are passed as
  a real array (:func:`wmr_gym.gradients.rollout.twin_rollouts`).

:func:`complex_loop` returns the compiled loop for a (kinematic, dynamic) pair of law
steps and a plant step. The twins are written as one module per pair into a cache folder
(:func:`cache_dir`) and compiled by numba with its disk cache: the first call
on a machine compiles (about 20 s for the paper's pair), later processes load it.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import math
import os
import sys
import tempfile
import textwrap
import threading
from pathlib import Path

from wmr_gym.atomic import atomic_write
from wmr_gym.jit import HAVE_NUMBA, fixed

__all__ = ["complex_loop", "complexify_source"]

_MATH = {
    "cos": "_cs_cos",
    "sin": "_cs_sin",
    "tan": "np.tan",
    "atan": "_cs_atan",
    "exp": "_cs_exp",
    "log": "np.log",
    "sqrt": "np.sqrt",
    "tanh": "np.tanh",
    "cosh": "np.cosh",
    "sinh": "np.sinh",
    "atan2": "_cs_atan2",
    "floor": "_cs_floor",
}
_NP = {"cos": "_cs_cos", "sin": "_cs_sin", "arctan": "_cs_atan", "exp": "_cs_exp"}
_ALLOC = {"empty", "zeros", "ones"}
_TWIN = "_cs_"
INLINE = "inline='always', "


def _re(z):
    return z.real


def _cs_abs(z):
    return -z if z.real < 0.0 else z


def _cs_max(a, b):
    return b if b.real > a.real else a


def _cs_min(a, b):
    return b if b.real < a.real else a


def _cs_mod(y, m):
    # the real part is the float kernel's own ``y % m`` (floored, as Python's and numba's), bit for bit: the
    # twin's value is the float loop's even where an angle is wrapped far past 2 pi (a spinning robot)
    return complex(y.real % m.real, y.imag - math.floor(y.real / m.real) * m.imag)


def _cs_floor(z):
    return math.floor(z.real)


# First-order twins of the transcendental functions: f(x + i y) = f(x) + i y f'(x), exact for the
# complex step's y ~ 1e-30 (the O(y^2) terms underflow), at the cost of one real evaluation of f and f'.
def _cs_cos(z):
    return complex(math.cos(z.real), -math.sin(z.real) * z.imag)


def _cs_sin(z):
    return complex(math.sin(z.real), math.cos(z.real) * z.imag)


def _cs_atan(z):
    x = z.real
    return complex(math.atan(x), z.imag / (1.0 + x * x))


def _cs_exp(z):
    e = math.exp(z.real)
    return complex(e, e * z.imag)


def _cs_atan2(y, x):
    yr, xr = y.real, x.real
    d = xr * xr + yr * yr
    slope = (xr * y.imag - yr * x.imag) / d if d > 0.0 else 0.0
    return math.atan2(yr, xr) + 1j * slope


#: First-order products and quotients, chosen by the operands' types when the twins compile (numba's
#: ``overload``): for two complex operands ``(a + i b)(c + i d) = ac + i (ad + bc)`` and
#: ``(a + i b) / (c + i d) = a/c + i (b - (a/c) d) / c``, exact to first order in the step (the dropped
#: terms are O(h^2) ~ 1e-60, below any rounding) and with real parts computed as the float kernel computes
#: them; a real operand costs two real operations, not a promotion to complex; reals and integers
#: (indices) multiply as they are.
_OPS = """
from numba.core import types as _types
from numba.extending import overload as _overload


def _cs_mul(a, b):
    return a * b


def _cs_div(a, b):
    return a / b


@_overload(_cs_mul, inline="always")
def _ov_cs_mul(a, b):
    ca, cb = isinstance(a, _types.Complex), isinstance(b, _types.Complex)
    if ca and cb:
        return lambda a, b: complex(a.real * b.real, a.real * b.imag + a.imag * b.real)
    if ca:
        return lambda a, b: complex(a.real * b, a.imag * b)
    if cb:
        return lambda a, b: complex(a * b.real, a * b.imag)
    return lambda a, b: a * b


@_overload(_cs_div, inline="always")
def _ov_cs_div(a, b):
    ca, cb = isinstance(a, _types.Complex), isinstance(b, _types.Complex)
    if cb:
        if ca:
            def both(a, b):
                r = a.real / b.real
                return complex(r, (a.imag - r * b.imag) / b.real)
            return both
        def over(a, b):
            r = a / b.real
            return complex(r, -(r * b.imag) / b.real)
        return over
    if ca:
        return lambda a, b: complex(a.real / b, a.imag / b)
    return lambda a, b: a / b
"""

_HELPERS = {
    f.__name__: f
    for f in (_re, _cs_abs, _cs_max, _cs_min, _cs_mod, _cs_floor, _cs_atan2, _cs_cos, _cs_sin, _cs_atan, _cs_exp)
}


def _call(name: str, *args: ast.expr) -> ast.Call:
    return ast.Call(func=ast.Name(id=name, ctx=ast.Load()), args=list(args), keywords=[])


class _Rewrite(ast.NodeTransformer):
    """The rules of the module docstring; ``twins`` maps a called kernel's name to its twin's name."""

    def __init__(self, twins: dict[str, str], calls: dict[str, str]) -> None:
        self.twins, self.calls = twins, calls

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.FunctionDef:
        node.decorator_list = []
        self.generic_visit(node)
        return node

    def visit_Compare(self, node: ast.Compare) -> ast.AST:
        self.generic_visit(node)
        if any(isinstance(op, (ast.Is, ast.IsNot, ast.In, ast.NotIn)) for op in node.ops):
            return node
        node.left = _call("_re", node.left)
        node.comparators = [_call("_re", c) for c in node.comparators]
        return node

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        self.generic_visit(node)
        if isinstance(node.op, ast.Mod):
            return _call("_cs_mod", node.left, node.right)
        if isinstance(node.op, ast.Mult):
            return _call("_cs_mul", node.left, node.right)
        if isinstance(node.op, ast.Div):
            return _call("_cs_div", node.left, node.right)
        return node

    def visit_AugAssign(self, node: ast.AugAssign) -> ast.AST:
        self.generic_visit(node)
        name = {ast.Mult: "_cs_mul", ast.Div: "_cs_div"}.get(type(node.op))
        if name is None:
            return node
        load = ast.parse(ast.unparse(node.target), mode="eval").body
        return ast.Assign(targets=[node.target], value=_call(name, load, node.value))

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        f = node.func
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
            if f.value.id == "math" and f.attr in _MATH:
                node.func = ast.parse(_MATH[f.attr], mode="eval").body
            elif f.value.id == "np" and f.attr in _NP:
                node.func = ast.Name(id=_NP[f.attr], ctx=ast.Load())
            elif f.value.id == "np" and f.attr in _ALLOC and not node.keywords:
                node.keywords = [ast.keyword(arg="dtype", value=ast.parse("np.complex128", mode="eval").body)]
            return node
        if isinstance(f, ast.Name):
            if f.id == "fixed":  # a constant no parameter moves (wmr_gym.jit.fixed): its real part
                node.func = ast.Name(id="_re", ctx=ast.Load())
            elif f.id == "int":
                node.args = [_call("_re", a) for a in node.args]
            elif f.id in ("abs", "max", "min"):
                node.func = ast.Name(id=f"_cs_{f.id}", ctx=ast.Load())
            elif f.id in self.calls:
                node.func = ast.Name(id=self.calls[f.id], ctx=ast.Load())
            elif f.id in self.twins:
                node.func = ast.Name(id=self.twins[f.id], ctx=ast.Load())
        return node


def _py(fn):
    return getattr(fn, "py_func", fn)


def _called_kernels(fn) -> dict[str, object]:
    """The compiled kernels a kernel calls by a global name."""
    py = _py(fn)
    out = {}
    for node in ast.walk(ast.parse(textwrap.dedent(inspect.getsource(py)))):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            target = py.__globals__.get(node.func.id)
            if target is not None and hasattr(target, "py_func") and target is not fixed:
                out[node.func.id] = target
    return out


def complexify_source(fn, twin_name: str, twins: dict[str, str], calls: dict[str, str] | None = None) -> str:
    """The source of ``fn``'s complex twin, named ``twin_name`` (the module docstring's rules)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(_py(fn))))
    node = tree.body[0]
    node.name = twin_name
    tree = _Rewrite(twins, calls or {}).visit(tree)
    return ast.unparse(ast.fix_missing_locations(tree))


class _Twins:
    """The complex twins of a set of kernels as the source of one module (a kernel's callees before it)."""

    def __init__(self) -> None:
        self.sources: list[str] = []
        self.constants: dict[str, object] = {}
        self.names: dict[int, str] = {}

    def twin(self, fn, calls: dict[str, str] | None = None) -> str:
        """The name of ``fn``'s twin in the module (``calls``: the called laws' twins, by parameter name)."""
        if id(fn) in self.names and not calls:
            return self.names[id(fn)]
        skip = calls or {}
        twins = {name: self.twin(child) for name, child in _called_kernels(fn).items() if name not in skip}
        name = f"{_TWIN}{_py(fn).__name__}_{len(self.sources)}"
        if not calls:
            self.names[id(fn)] = name
        source = complexify_source(fn, name, twins, calls)
        glob = _py(fn).__globals__
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Name) and node.id in glob and node.id not in twins:
                value = glob[node.id]
                if isinstance(value, (bool, int, float)):
                    self.constants[node.id] = value
        self.sources.append(source)
        return name

    def module_text(self, driver: str) -> str:
        head = ["import math", "", "import numpy as np", "from numba import njit, prange", ""]
        head += [f"{k} = {v!r}" for k, v in sorted(self.constants.items())] + [_OPS]
        helpers = [f"@njit(inline='always', error_model='numpy', cache=True)\n{inspect.getsource(f)}" for f in
                   _HELPERS.values()]  # fmt: skip
        # Every twin but the last (the run, which the driver calls) is inlined into its caller: the float loop
        # calls the laws through function pointers, the twin loop (one per triple) can inline them, and
        # inlining the laws and their helpers cuts a quarter of the twin loop's time.
        last = len(self.sources) - 1
        kernels = [f"@njit({'' if k == last else INLINE}error_model='numpy', cache=True)\n{src}\n"
                   for k, src in enumerate(self.sources)]  # fmt: skip
        loop = f"@njit(error_model='numpy', cache=True, parallel=True){driver}"
        return "\n".join(head) + "\n\n" + "\n\n".join(helpers + kernels) + "\n\n" + loop


def cache_dir() -> Path:
    """Where the generated modules (and numba's cache of them) live: $WMRTRACK_CACHE or ~/.cache/wmrtrack."""
    root = Path(os.environ.get("WMRTRACK_CACHE", Path.home() / ".cache" / "wmrtrack"))
    return root / "complex_twins"


#: Seconds the first compile of one controller-plant pair's twins takes on the project's 2-core machine.
TWIN_COMPILE_SECONDS = (150, 300)


def _announce_if_cold(folder: Path, digest: str, names: str) -> None:
    """Say, before a first compile of these twins, that it is coming and about how long it takes."""
    if any((folder / "__pycache__").glob(f"twins_{digest}.*.nbi")):
        return
    lo, hi = TWIN_COMPILE_SECONDS
    print(
        f"compiling the exact-gradient twins of {names} (once per version of the code, about {lo // 60}-{hi // 60} "
        "minutes on 2 cores; later runs load them from the cache) ...",
        file=sys.stderr,
        flush=True,
    )


def _load(text: str, names: str = "a controller and a plant"):
    """Import the generated module from the cache folder (written once; numba caches its compiled code)."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:20]
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"twins_{digest}.py"
        if not path.exists():
            atomic_write(path, text)
    except OSError:  # a read-only home: a private temporary folder (compiled again in each process)
        folder = Path(tempfile.mkdtemp(prefix="wmrtrack-twins-"))
        path = folder / f"twins_{digest}.py"
        atomic_write(path, text)
    _announce_if_cold(folder, digest, names)
    name = f"wmrtrack_twins_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


_LOCK = threading.Lock()
_LOOPS: dict[tuple[int, int, int], object] = {}

_DRIVER = """
def _cs_loop(kin_p, kin_s, dyn_p, dyn_s, refs, ints, reals, scal, plant, act, noise, acc, rec):
    for i in prange(kin_p.shape[0]):
        {run_one}(i, 0, 0, 0, kin_p, kin_s, dyn_p, dyn_s, refs, ints, reals, scal, plant, act, noise, acc, rec)
"""


def complex_loop(kin_step, dyn_step, plant_step=None):
    """The compiled complex loop for these law steps and plant step (None: the paper's): ``loop(kin_p, kin_s,
    dyn_p, dyn_s, refs, ints, reals, scal, plant, act, noise, acc, rec)`` with complex ``*_p``, ``*_s``,
    ``refs``, ``reals`` and ``acc`` (and ``plant``, to differentiate in the plant's constants)."""
    if not HAVE_NUMBA:
        raise RuntimeError("exact gradients need numba (the compiled loop)")
    if plant_step is None:
        from wmr_gym.loops.fast_path import direct_calls

        plant_step = direct_calls()["adv"]
    key = (id(kin_step), id(dyn_step), id(plant_step))
    with _LOCK:
        if key not in _LOOPS:
            from wmr_gym.loops import compiled

            twins = _Twins()
            calls = {"kin": twins.twin(kin_step), "dyn": twins.twin(dyn_step), "adv": twins.twin(plant_step)}
            calls.update({name: calls[arg] for name, arg in compiled.DIRECT_CALLS.items()})  # one triple a loop
            run_one = twins.twin(compiled._run_one, calls)
            names = ", ".join(getattr(f, "__name__", str(f)) for f in (kin_step, dyn_step, plant_step))
            module = _load(twins.module_text(_DRIVER.format(run_one=run_one)), names)
            _LOOPS[key] = (module._cs_loop, kin_step, dyn_step, plant_step)  # the steps keep their ids alive
        return _LOOPS[key][0]
