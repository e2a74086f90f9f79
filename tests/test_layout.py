"""The layout's rules, read off the source (AST): which room may import which, no cycles, short functions.

Every ``import`` and ``from ... import`` of the project's own packages counts, at
module level or inside a function. A broken rule names both files.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("wmr_gym", "tuners", "baselines")
from tuners.experiments import COMMANDS as EXPERIMENT_CLIS  # noqa: E402

#: room -> the rooms it may import (its own always); a room is a module-name prefix.
ALLOWED: dict[str, tuple[str, ...]] = {
    "wmr_gym": (),
    "tuners.contract": (),
    "tuners.algorithms": ("tuners.contract",),
    "tuners.integrations": ("tuners.contract",),
    "tuners.harness": ("tuners.contract", "wmr_gym"),
    "tuners.analysis": ("tuners.harness.rows", "tuners.contract.serial"),
    # wmr_gym.atomic: files written whole; wmr_gym.runtime.gains_file and wmr_gym.ros: the formats of the gains
    # file, the node's and Nav2's parameter files and the rosbag2 runs, each written once
    "tuners.reporting": (
        "tuners.analysis",
        "tuners.harness.rows",
        "tuners.contract.serial",
        "wmr_gym.atomic",
        "wmr_gym.runtime.gains_file",
        "wmr_gym.ros",
    ),
    "tuners.experiments": (
        "tuners.contract",
        "tuners.algorithms",
        "tuners.integrations",
        "tuners.harness",
        "tuners.analysis",
        "tuners.reporting",
        "wmr_gym",
    ),
    "baselines": ("wmr_gym", "tuners.contract", "tuners.harness", "tuners.analysis", "tuners.reporting"),
    # the package itself registers the algorithms; the thin CLIs hand over to their experiment
    "tuners": ("tuners.contract", "tuners.algorithms"),
    # the `wmrtrack` console script: the table of commands (it imports each command's module by name)
    "tuners.commands": ("tuners.experiments",),
}
#: third-party modules a room may not import
FORBIDDEN_LIBS: dict[str, tuple[str, ...]] = {"tuners.analysis": ("matplotlib",), "tuners.contract": ("matplotlib",)}


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def room_of(module: str) -> str:
    if module in {f"tuners.{c}" for c in EXPERIMENT_CLIS}:
        return "tuners.cli_entry"
    for room in sorted(ALLOWED, key=len, reverse=True):
        if module == room or module.startswith(room + "."):
            return room
    return module


def imports_of(path: Path, root: Path = ROOT) -> list[tuple[str, int]]:
    """(imported module, line) for every import of the project's packages in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = set()  # imports under `if TYPE_CHECKING:` are annotations, not imports at run time
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test).endswith("TYPE_CHECKING"):
            typing_only |= {id(n) for child in node.body for n in ast.walk(child)}
    out = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, node.lineno))
            # `from tuners.experiments import study` imports the module tuners.experiments.study
            out += [
                (f"{node.module}.{a.name}", node.lineno)
                for a in node.names
                if _is_module(f"{node.module}.{a.name}", root)
            ]
    return [(m, n) for m, n in out if m.split(".")[0] in PACKAGES or m.split(".")[0] in ("matplotlib",)]


def _is_module(name: str, root: Path = ROOT) -> bool:
    p = root.joinpath(*name.split("."))
    return p.with_suffix(".py").exists() or (p / "__init__.py").exists()


def project_files(root: Path = ROOT) -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (root / pkg).rglob("*.py"))


def _family(module: str) -> str:
    """An experiment's own modules share its first word: study, study_problems, study_settings."""
    return module.rsplit(".", 1)[-1].split("_")[0]


def rule_breaks(files: list[Path], root: Path = ROOT) -> list[str]:
    """Every import that breaks a room's rule, as 'a.py:line imports b: why'."""
    breaks = []
    for path in files:
        me = module_name(path, root)
        mine = room_of(me)
        for target, line in imports_of(path, root):
            where = f"{path.relative_to(root)}:{line} imports {target}"
            if target.split(".")[0] == "matplotlib":
                if any(mine == r for r, libs in FORBIDDEN_LIBS.items() if "matplotlib" in libs):
                    breaks.append(f"{where}: {mine} never draws")
                continue
            theirs = room_of(target)
            if theirs == mine or target == "tuners" and mine.startswith("tuners"):
                if mine == "tuners.experiments" and target.startswith("tuners.experiments."):
                    if _family(target) != _family(me) and target != "tuners.experiments":
                        breaks.append(f"{where}: an experiment never imports another experiment")
                continue
            if mine == "tuners.cli_entry":
                if target != f"tuners.experiments.{me.rsplit('.', 1)[-1]}":
                    breaks.append(f"{where}: a python -m entry point only hands over to its experiment")
                continue
            allowed = ALLOWED.get(mine, ())
            if not any(target == a or target.startswith(a + ".") for a in allowed):
                breaks.append(f"{where}: {mine} may import only {', '.join(allowed) or 'itself'}")
    return breaks


def import_cycles(files: list[Path], root: Path = ROOT) -> list[list[str]]:
    """Cycles among the project's modules (each as the modules around it)."""
    graph: dict[str, set[str]] = defaultdict(set)
    for path in files:
        me = module_name(path, root)
        for target, _ in imports_of(path, root):
            if target.split(".")[0] in PACKAGES and _is_module(target, root) and target != me:
                if not me.startswith(target + "."):  # a module importing its own package's __init__
                    graph[me].add(target)
    cycles, state = [], {}

    def visit(node, stack):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt) :] + [nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    return cycles


def test_every_import_keeps_to_its_room():
    breaks = rule_breaks(project_files())
    assert not breaks, "imports that break the layout's rules:\n" + "\n".join(breaks)


def test_there_is_no_import_cycle():
    cycles = import_cycles(project_files())
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_function_is_longer_than_60_lines_outside_the_compiled_kernels():
    long = []
    for path in project_files():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                kernel = any(ast.unparse(d).split("(")[0].endswith("kernel") for d in node.decorator_list)
                n = node.end_lineno - node.lineno + 1
                if n > 60 and not kernel:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n} lines)")
    assert not long, "functions over 60 lines:\n" + "\n".join(long)


def _tree(root: Path, files: dict[str, str]) -> list[Path]:
    """A small source tree of real files under ``root`` (packages get their __init__)."""
    out = []
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        for parent in path.relative_to(root).parents:
            if str(parent) != ".":
                (root / parent / "__init__.py").touch()
        path.write_text(text)
        out.append(path)
    return out


@pytest.mark.parametrize(
    "source, expected",
    [
        ("from tuners.harness.cells import run_cell\n", "tuners/algorithms/bad.py:1 imports tuners.harness.cells"),
        ("import wmr_gym\n", "tuners/contract/bad.py:1 imports wmr_gym"),
        ("from tuners.experiments import limits\n", "tuners/experiments/bad.py:1 imports tuners.experiments.limits"),
        ("import matplotlib.pyplot as plt\n", "tuners/analysis/bad.py:1 imports matplotlib.pyplot"),
        ("from tuners.harness.cli import names\n", "wmr_gym/bad.py:1 imports tuners.harness.cli"),
    ],
)
def test_a_deliberately_bad_import_is_named_with_both_files(tmp_path, source, expected):
    room = expected.split("/bad.py")[0]
    files = _tree(tmp_path, {f"{room}/bad.py": source, "tuners/experiments/limits.py": "", "tuners/harness/cli.py": ""})
    breaks = rule_breaks([files[0]], tmp_path)
    assert len(breaks) == 1 and breaks[0].startswith(expected), breaks


def test_a_cycle_is_named(tmp_path):
    files = _tree(
        tmp_path,
        {
            "tuners/harness/a_mod.py": "from tuners.harness import b_mod\n",
            "tuners/harness/b_mod.py": "import tuners.harness.a_mod\n",
        },
    )
    assert import_cycles(files, tmp_path) == [["tuners.harness.a_mod", "tuners.harness.b_mod", "tuners.harness.a_mod"]]


# --- the layers of wmr_gym (docs/architecture.md) ----------------------------------------------------------------

#: wmr_gym's layers, lowest first: a module imports only its own layer and the layers below.
WMR_LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "core",
        (
            "wmr_gym.config",
            "wmr_gym.jit",
            "wmr_gym.libm",
            "wmr_gym.model",
            "wmr_gym.fractional",
            "wmr_gym.lqr",
            "wmr_gym.tracking_errors",
            "wmr_gym.cost",
            "wmr_gym.gains",
            "wmr_gym.search_space",
            "wmr_gym.loops.layout",
            "wmr_gym.loops.fast_path",
            "wmr_gym.atomic",
            "wmr_gym.input_files",
        ),
    ),
    ("parts", ("wmr_gym.controllers", "wmr_gym.plants", "wmr_gym.tasks")),
    ("loops", ("wmr_gym.loops",)),
    ("simulator", ("wmr_gym.simulator",)),
    ("problem", ("wmr_gym.problem", "wmr_gym.constraints", "wmr_gym.oracle", "wmr_gym.rendering")),
    ("gradients", ("wmr_gym.gradients",)),
    ("runtime", ("wmr_gym.runtime", "wmr_gym.ros")),
    ("api", ("wmr_gym.objective", "wmr_gym.envs", "wmr_gym.problem_file", "wmr_gym.bench", "wmr_gym")),
)
#: What the generic loops may know of the parts: their base classes, never a specific controller or plant
#: (the paper's fast path is registered into wmr_gym.loops.fast_path by the parts themselves).
LOOPS_MAY_SEE = ("wmr_gym.controllers.base", "wmr_gym.plants.base")


def wmr_layer(module: str) -> int:
    best, index = "", None
    for i, (_, prefixes) in enumerate(WMR_LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > len(best):
                best, index = prefix, i
    if index is None:
        raise KeyError(f"{module} is in no layer of WMR_LAYERS: add it")
    return index


def wmr_layer_breaks(files: list[Path], root: Path = ROOT) -> list[str]:
    """Every import inside wmr_gym that goes up a layer, or from the loops to a specific part."""
    breaks = []
    for path in files:
        me = module_name(path, root)
        if not me.startswith("wmr_gym"):
            continue
        for target, line in imports_of(path, root):
            if not target.startswith("wmr_gym") or not _is_module(target, root) or me.startswith(target + "."):
                continue
            where = f"{path.relative_to(root)}:{line} imports {target}"
            mine, theirs = wmr_layer(me), wmr_layer(target)
            if theirs > mine:
                breaks.append(f"{where}: layer {WMR_LAYERS[mine][0]} may not import layer {WMR_LAYERS[theirs][0]}")
            elif WMR_LAYERS[mine][0] == "loops" and WMR_LAYERS[theirs][0] == "parts" and target not in LOOPS_MAY_SEE:
                breaks.append(f"{where}: the generic loops never import a specific controller or plant")
    return breaks


def test_wmr_gym_imports_only_downward_and_its_loops_name_no_controller():
    breaks = wmr_layer_breaks(project_files())
    assert not breaks, "imports against wmr_gym's layers:\n" + "\n".join(breaks)


def test_every_wmr_gym_module_has_a_layer():
    for path in (ROOT / "wmr_gym").rglob("*.py"):
        wmr_layer(module_name(path))  # raises for a module no layer names


@pytest.mark.parametrize(
    "module, source, expected",
    [
        ("wmr_gym/config.py", "from wmr_gym.simulator import simulate\n", "layer core may not import layer simulator"),
        ("wmr_gym/loops/numpy_loop.py", "from wmr_gym.controllers.fopid import fopid\n", "never import a specific"),
    ],
)
def test_a_deliberately_upward_import_is_named(tmp_path, module, source, expected):
    files = _tree(tmp_path, {module: source, "wmr_gym/simulator.py": "", "wmr_gym/controllers/fopid.py": ""})
    breaks = wmr_layer_breaks([files[0]], tmp_path)
    assert len(breaks) == 1 and expected in breaks[0], breaks


def test_no_package_imports_the_tools_and_the_tools_import_no_cycle():
    tools = sorted((ROOT / "tools").glob("*.py"))
    into_tools = [
        str(p.relative_to(ROOT))
        for p in project_files()
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
        if isinstance(node, ast.ImportFrom)
        and (node.module or "").split(".")[0] == "tools"
        or isinstance(node, ast.Import)
        and any(a.name.split(".")[0] == "tools" for a in node.names)
    ]
    assert not into_tools
    assert not import_cycles(project_files() + tools)
