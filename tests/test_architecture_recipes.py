"""The four recipes of docs/architecture.md (a controller, a plant, a tuner, an experiment) run as written."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "architecture.md"
RECIPES = ("add a controller", "add a plant", "add a tuner", "add an experiment")


def recipes() -> dict[str, str]:
    """Each recipe's title and its Python block."""
    text = PAGE.read_text()
    out = {}
    for title, body in re.findall(r"^## Recipe: (.+?)\n(.*?)(?=^## |\Z)", text, re.S | re.M):
        blocks = re.findall(r"^```python\n(.*?)^```", body, re.S | re.M)
        assert len(blocks) == 1, f"recipe {title!r} has {len(blocks)} Python blocks"
        out[title] = blocks[0]
    return out


def test_the_page_has_the_four_recipes():
    assert tuple(recipes()) == RECIPES


@pytest.mark.slow
@pytest.mark.parametrize("title", RECIPES)
def test_each_recipe_runs_as_written(tmp_path, title):
    script = tmp_path / "recipe.py"
    script.write_text(recipes()[title])
    env = {"MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HOME": str(Path.home())}
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=900,
                          env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
