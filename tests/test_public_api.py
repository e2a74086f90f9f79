"""The public API is the packages' roots: what the README, the docs and the notebooks import, and nothing deeper."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import tuners
import wmr_gym

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("wmr_gym", "tuners", "baselines")
#: an import of one of the project's packages: `import a.b` or `from a.b import c`
IMPORT = re.compile(r"^\s*(?:from\s+([\w.]+)\s+import|import\s+([\w.]+))", re.M)


def _code_of(path: Path) -> str:
    if path.suffix == ".ipynb":
        cells = json.loads(path.read_text())["cells"]
        return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    return "\n".join(re.findall(r"^```python\n(.*?)^```", path.read_text(), re.S | re.M))


def _taught_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "notebooks").glob("*.ipynb"))]


def deep_imports(code: str) -> list[str]:
    """The imports of the project's packages below their roots (``wmr_gym.tasks``, ``tuners.harness.store``)."""
    found = [a or b for a, b in IMPORT.findall(code)]
    return [m for m in found if m.split(".")[0] in PACKAGES and "." in m]


def test_the_scanner_sees_a_deep_import():
    assert deep_imports("import numpy\nfrom wmr_gym import make_objective\nfrom tuners.harness.store import x") == [
        "tuners.harness.store"
    ]


@pytest.mark.parametrize("path", _taught_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_readme_docs_and_notebooks_import_only_from_the_roots(path):
    assert not deep_imports(_code_of(path)), f"{path.name} teaches deep imports: use the package roots"


@pytest.mark.parametrize("package", [wmr_gym, tuners], ids=lambda m: m.__name__)
def test_every_public_name_of_a_root_resolves(package):
    missing = [name for name in package.__all__ if getattr(package, name, None) is None]
    assert not missing


def test_the_names_a_newcomer_needs_are_at_the_roots():
    needed = "make_objective make_problem load_problem load_job RobotParams available_controllers available_plants"
    for name in (*needed.split(), "controller_spec", "PathTask", "random_path", "make_robust_objective"):
        assert name in wmr_gym.__all__
    for name in ("make_tuner", "available_tuners", "read_rows", "summarise", "save_checkpoint", "tune"):
        assert name in tuners.__all__
